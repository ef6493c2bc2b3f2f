"""The servo loop on hardware: a controller, an arm behind its limits and a feature
source, run until the features reach the goal, a marker stays lost, or the step budget
runs out; the episode's record is the benchmark harness's (``pkm-gym report`` reads it),
with the same outcomes: success, ``features_lost``, ``timeout``, ``source_ended``
when a video or an image folder runs out of frames, and the arm's own when its driver
raises ``ArmStoppedError`` (``protective_stop``, ``connection_lost``, ...)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pkm_gym.controllers.base import Controller
from pkm_gym.hardware.guard import LimitedArm
from pkm_gym.hardware.protocols import ArmStoppedError, FeatureReading, FeatureSource, JointArm
from pkm_gym.measurement import Measurement, ServoSpec

from ..harness.episode import step_times
from ..harness.step_log import StepLog


def servo_spec(arm: JointArm, source: FeatureSource) -> ServoSpec:
    """The spec of ``arm`` seen by ``source``, to build a controller from."""
    return ServoSpec(
        len(arm.q_low), arm.q_low, arm.q_high, arm.max_step, source.n_points, source.image_size
    )


def servo(
    controller: Controller,
    arm: JointArm,
    source: FeatureSource,
    goal_px: np.ndarray,
    budget: int = 200,
    success_px: float = 1.0,
    lost_steps: int = 30,
    on_step: Callable[[Measurement, FeatureReading, np.ndarray | None], None] | None = None,
) -> dict[str, Any]:
    """Run ``controller`` on ``arm`` and ``source`` towards ``goal_px`` (2k,) px for at
    most ``budget`` steps. Success: every marker seen and the RMS error at most
    ``success_px`` px after a step; ``features_lost``: a marker unseen for more than
    ``lost_steps`` frames; ``source_ended``: no next frame (the last action, which
    led to no measurement, is left out of the step log). Every command goes through
    ``LimitedArm``. An ``ArmStoppedError`` from the arm during a step ends the episode with
    its ``outcome`` as the failure and no further call to the arm; that step, which
    led to no measurement, is left out of the step log and the iterations, and
    ``arm_stop`` holds its index and the driver's detail (None when the arm never
    stopped). ``on_step(m, reading, action)`` sees each measurement, its frame and the
    action taken on it (None for the last). Returns the harness's record fields
    (``episode.Episode``) with ``joint_limit_clips``, ``refused_commands`` and
    ``arm_stop``."""
    if budget < 1 or success_px <= 0 or lost_steps < 1:
        raise ValueError("need budget >= 1, success_px > 0 and lost_steps >= 1")
    limited, goal, reading, m = _first_measurement(controller.spec, arm, source, goal_px)
    log, lost = StepLog(controller.spec), np.zeros(controller.spec.n_points, dtype=int)
    errors, phases, path = [m.rms_px], [], 0.0
    act_seconds = move_seconds = 0.0
    failure, success, stop = None, False, None
    controller.reset(m)
    while len(phases) < budget:
        log.measured(m)
        start = time.perf_counter()
        action = controller.act(m)
        acted = time.perf_counter()
        log.acted(action)
        phases.append(controller.phase)
        if on_step is not None:
            on_step(m, reading, action)
        try:
            path += float(np.linalg.norm(limited.command(action)))
            reading = source.read()
            q = limited.read_joints()
        except EOFError:  # a video or an image folder ran out
            failure = "source_ended"
            log.actions.pop()  # it led to no measurement
            move_seconds += time.perf_counter() - acted
            break
        except ArmStoppedError as error:  # nothing more is sent to the arm
            failure, stop = error.outcome, {"step": len(phases) - 1, "detail": error.detail}
            log.actions.pop()  # it led to no measurement
            phases.pop()
            break
        m = Measurement(reading.features_px, goal, reading.visible, q)
        act_seconds += acted - start
        move_seconds += time.perf_counter() - acted
        errors.append(m.rms_px)
        lost = np.where(m.visible, 0, lost + 1)
        if (lost > lost_steps).any():
            failure = "features_lost"
            break
        if m.visible.all() and errors[-1] <= success_px:
            success = True
            break
    if failure != "source_ended" and stop is None:  # else m, logged, is the last one
        log.measured(m)
        if on_step is not None:
            on_step(m, reading, None)
    return {
        "success": success,
        "iterations": len(phases),
        "final_px": errors[-1],
        "joint_path_rad": path,
        "failure": failure or (None if success else "timeout"),
        **step_times(len(phases), act_seconds, move_seconds, None),
        "errors_px": errors,
        "phases": phases,
        **_hardware_fields(controller, log, limited, stop),
    }


def _first_measurement(
    spec: ServoSpec, arm: JointArm, source: FeatureSource, goal_px: np.ndarray
) -> tuple[LimitedArm, np.ndarray, FeatureReading, Measurement]:
    """``arm`` behind its limits, the goal (2k,) px, the first frame and its measurement
    (the joints read through the limits); ValueError where ``spec`` is not that of ``arm``
    and ``source`` (``servo_spec``) or the first frame misses a marker."""
    limited = LimitedArm(arm)
    if servo_spec(arm, source) != spec:
        raise ValueError("the controller was built for another arm or camera (servo_spec)")
    goal = np.asarray(goal_px, dtype=float).ravel()
    reading = source.read()
    if not reading.visible.all():
        raise ValueError("the first frame does not show every marker: nothing to start from")
    m = Measurement(reading.features_px, goal, reading.visible, limited.read_joints())
    return limited, goal, reading, m


def _hardware_fields(
    controller: Controller, log: StepLog, limited: LimitedArm, stop: dict[str, Any] | None
) -> dict[str, Any]:
    """The record's fields after the error and phase lists: no Jacobian cosines (no
    exact Jacobian on hardware), the controller's events, the step log, the limits' clip
    and refusal counts and the arm's stop."""
    return {
        "jacobian_cosines": None,
        "events": [list(event) for event in controller.events],
        "steps": log.to_record(),
        "joint_limit_clips": limited.clipped,
        "refused_commands": limited.refusals,
        "arm_stop": stop,
    }
