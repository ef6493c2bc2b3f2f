"""One scored episode: a controller on one seeded task, with everything the harness
reports about it."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import numpy as np

from pkm_gym import controllers
from pkm_gym.controllers.models.shipped_models import NAME
from pkm_gym.controllers.registry import LEARNED_PREFIXES, SB3_PREFIX, parse_controller
from pkm_gym.measurement import ServoSpec

from .step_log import StepLog


def split_controller_list(text: str) -> list[str]:
    """Comma-separated controller specs, commas inside brackets kept; ValueError for
    unbalanced brackets or a spec given twice."""
    specs, depth, current = [], 0, ""
    for char in text:
        depth += {"[": 1, "]": -1}.get(char, 0)
        if depth not in (0, 1):
            raise ValueError(f"unbalanced brackets in controllers {text!r}")
        if char == "," and depth == 0:
            specs.append(current)
            current = ""
        else:
            current += char
    if depth:
        raise ValueError(f"unbalanced brackets in controllers {text!r}")
    specs.append(current)
    specs = [spec.strip() for spec in specs if spec.strip()]
    twice = sorted({spec for spec in specs if specs.count(spec) > 1})
    if twice:
        raise ValueError(f"controller {twice[0]!r} given twice")
    return specs


def trusted(spec: str) -> str:
    """``spec`` with ``trust=true`` added when it names a stable-baselines3 model by path,
    which lets it load SB3's pickle files (they can run code); other specs, shipped
    models among them, as they are."""
    spec = spec.strip()
    name = spec.partition("[")[0]
    if not name.startswith(SB3_PREFIX) or NAME.fullmatch(name[len(SB3_PREFIX) :]):
        return spec
    return f"{spec[:-1]},trust=true]" if spec.endswith("]") else f"{spec}[trust=true]"


def make_controller(spec: str, env: gym.Env) -> controllers.Controller:
    """The controller of ``spec`` (``controllers.make``) for ``env``."""
    return controllers.make(spec, env)


def reads_privileged(spec: str) -> bool:
    """Whether the controller of ``spec`` reads the simulator's privileged info."""
    name = parse_controller(spec)[0]
    return name in controllers.CONTROLLERS and controllers.CONTROLLERS[name].privileged


def make_measuring_controller(
    spec: str, servo_spec: ServoSpec, learned_env: Callable[[], gym.Env]
) -> controllers.Controller:
    """The controller of ``spec`` built from ``servo_spec`` alone, for measurements that
    hold no privileged info (a step log, a real or a simulated arm); a learned policy or
    Jacobian from ``learned_env()``, the env it was trained for. ValueError for a controller that
    reads privileged info."""
    name, params = parse_controller(spec)
    if reads_privileged(spec):
        raise ValueError(
            f"{name} reads the simulator's privileged info, which measurements from a step "
            "log or an arm do not hold"
        )
    if name.startswith(LEARNED_PREFIXES):
        return controllers.make(name, learned_env(), **params)
    return controllers.make(name, servo_spec, **params)


def step_times(
    iterations: int, act_s: float, env_s: float, privileged_s: float | None
) -> dict[str, float | None]:
    """A record's timing fields, ms per step: ``act`` plus the env's step (``env_s``, s,
    its privileged analysis ``privileged_s`` included; None where not measured)."""
    per_step = 1000.0 / max(iterations, 1)
    return {
        "wall_ms_per_step": per_step * (act_s + env_s),
        "act_ms_per_step": per_step * act_s,
        "env_ms_per_step": per_step * env_s,
        "privileged_ms_per_step": None if privileged_s is None else per_step * privileged_s,
    }


def final_pose_error(info_or_error: dict[str, Any] | np.ndarray) -> dict[str, float | None]:
    """A record's final pose error fields from the env's last ``info`` (or the error
    itself): the hand's position error (mm) and orientation error (deg) from its goal
    pose, eye-in-hand the wrist camera's (``privileged_pose_error``, analysis only); None
    without privileged info."""
    error = (
        info_or_error.get("privileged_pose_error")
        if isinstance(info_or_error, dict)
        else info_or_error
    )
    return {
        "final_position_error_mm": None if error is None else 1000.0 * float(error[0]),
        "final_orientation_error_deg": None if error is None else float(np.degrees(error[1])),
    }


def _cosine(a: np.ndarray, b: np.ndarray) -> float | None:
    norms = float(np.linalg.norm(a) * np.linalg.norm(b))
    return float(a @ b / norms) if norms > 0 else None


class Episode:
    """A controller on ``env.reset(seed=seed)``, step by step: iterate ``steps()`` (it
    yields the latest info after the reset and after each env step), then read
    ``record()``, whole from the yield at which ``done`` turns true (a viewer stepping
    by hand reads it there). ``run_episode`` does both."""

    def __init__(
        self,
        env: gym.Env,
        controller: controllers.Controller,
        seed: int,
        keep_tangents: bool = False,
        log_steps: bool = True,
    ) -> None:
        self.env, self.controller, self.seed = env, controller, seed
        self.keep_tangents = keep_tangents
        self.log = StepLog(controller.spec) if log_steps else None
        self.errors: list[float] = []
        self.cosines: list[float | None] = []
        self.phases: list[str] = []
        self.tangents: dict[str, list] = {"estimated": [], "exact": []}
        self.path_length, self.iterations = 0.0, 0
        self.act_seconds = self.env_seconds = self.privileged_seconds = 0.0
        self.info: dict[str, Any] = {}
        #: Whether the env has ended the episode (its last info is the latest one yielded).
        self.done = False

    def steps(self) -> Iterator[dict[str, Any]]:
        env, controller = self.env, self.controller
        obs, info = env.reset(seed=self.seed)
        measurement = controller.measure(obs, info)
        controller.reset(measurement)
        self.info = info
        self.errors.append(float(info["rms_px"]))
        yield info
        terminated = truncated = False
        base = env.unwrapped
        while not (terminated or truncated):
            if self.log is not None:
                self.log.measured(measurement)
            start = time.perf_counter()
            action = controller.act(measurement)
            acted = time.perf_counter()
            if self.log is not None:
                self.log.acted(action)
            self.phases.append(controller.phase)
            estimate = controller.jacobian_estimate
            exact = info.get("privileged_jacobian")
            q_before = info.get("privileged_q")
            privileged_before = getattr(base, "privileged_seconds", 0.0)
            stepped = time.perf_counter()
            obs, _, terminated, truncated, info = env.step(action)
            measurement = controller.measure(obs, info)
            self.env_seconds += time.perf_counter() - stepped
            self.act_seconds += acted - start
            self.privileged_seconds += getattr(base, "privileged_seconds", 0.0) - privileged_before
            self.iterations += 1
            self.info = info
            self.errors.append(float(info["rms_px"]))
            if q_before is not None:
                self.path_length += float(np.linalg.norm(info["privileged_q"] - q_before))
            if estimate is not None and exact is not None and np.any(action):
                direction = action / np.linalg.norm(action)
                self.cosines.append(_cosine(estimate @ direction, exact @ direction))
                if self.keep_tangents:
                    self.tangents["estimated"].append((estimate @ direction).tolist())
                    self.tangents["exact"].append((exact @ direction).tolist())
            self.done = terminated or truncated
            if self.done and self.log is not None:
                self.log.measured(measurement)  # the last one: the record is whole at this yield
            yield info

    def record(self) -> dict[str, Any]:
        """Success, iterations (env steps, exploration included), final RMS pixel error,
        final pose error (``final_pose_error``: mm, deg), joint path length (rad, sum of
        |dq|_2), failure reason (the env's, or "timeout" when truncated), mean wall time
        per step (ms): the controller's ``act``, the env's step with its decoding into a
        measurement, the part of that step spent on the privileged analysis (the exact
        Jacobian and pose error the harness asks for), and act plus step; per-step RMS
        error (px, from the start), the controller's phase at each step, and, where the
        controller estimates a Jacobian, the per-step cosine between its estimate and the
        exact one along the step direction; with ``keep_tangents`` also the estimated and
        exact directional derivatives J u (px/rad) for the report's Figure 3.4."""
        info = self.info
        record: dict[str, Any] = {
            "success": bool(info["is_success"]),
            "iterations": self.iterations,
            "final_px": float(info["rms_px"]),
            **final_pose_error(info),
            "joint_path_rad": self.path_length,
            "failure": info["failure"] or (None if info["is_success"] else "timeout"),
            **step_times(
                self.iterations, self.act_seconds, self.env_seconds, self.privileged_seconds
            ),
            "errors_px": self.errors,
            "phases": self.phases,
            "jacobian_cosines": (
                self.cosines if self.controller.jacobian_estimate is not None else None
            ),
            "events": [list(event) for event in self.controller.events],
        }
        if self.keep_tangents and self.tangents["estimated"]:
            record["tangents"] = self.tangents
        if self.log is not None:
            record["steps"] = self.log.to_record()
        return record


def run_episode(
    env: gym.Env,
    controller: controllers.Controller,
    seed: int,
    keep_tangents: bool = False,
    log_steps: bool = True,
) -> dict[str, Any]:
    """Run ``controller`` on ``env.reset(seed=seed)`` until terminated or truncated and
    return ``Episode.record()`` (with ``log_steps``, its ``steps`` log for replay)."""
    episode = Episode(env, controller, seed, keep_tangents, log_steps)
    for _ in episode.steps():
        pass
    return episode.record()
