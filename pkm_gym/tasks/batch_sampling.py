"""Seeded task sampling for a batch of arms (the native vector env and its task bank):
a candidate per pending arm each round, tested together (``Sensor.view_q``, the
compiled first pass of ``view_prefilter``, the batched line of sight), with the
single env's rules for goals and starts."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.compiled.view_prefilter import possibly_viewable
from pkm_gym.sensor import Sensor
from pkm_gym.tasks.line_of_sight import SightLines
from pkm_gym.tasks.sampling import GOAL_DRAWS, GOAL_TRIES, INIT_TRIES
from pkm_gym.tasks.sight import LOS_CLEARANCE, unoccluded_batch
from pkm_gym.tasks.spec import TaskSpec


def viewable_batch(
    spec: TaskSpec,
    sensor: Sensor,
    sight: SightLines | None,
    data: mujoco.MjData,
    candidates: np.ndarray,
) -> np.ndarray:
    """Mask (M,) of the candidate configurations (M, joints; rad) the task may use: the
    view of all of them at once (``Sensor.view_q``: margin, depth, camera height; with
    numba, only of those ``view_prefilter`` does not rule out), then, with
    ``spec.line_of_sight``, the line of sight of the survivors (``unoccluded_batch``
    with ``sight``, SightLines of the sensor's model)."""
    limits = (spec.margin_px, spec.min_depth, spec.max_depth, spec.min_camera_height)
    possible = possibly_viewable(sensor, candidates, *limits)
    if possible is None:
        return _viewable_exact(spec, sensor, sight, data, candidates)
    ok = np.zeros(len(candidates), dtype=bool)
    rows = np.flatnonzero(possible)
    if len(rows):
        ok[rows] = _viewable_exact(spec, sensor, sight, data, candidates[rows])
    return ok


def _viewable_exact(
    spec: TaskSpec,
    sensor: Sensor,
    sight: SightLines | None,
    data: mujoco.MjData,
    candidates: np.ndarray,
) -> np.ndarray:
    """``viewable_batch`` without the compiled first pass: the exact view and line of
    sight of every candidate (M, joints; rad)."""
    pixels, depths, heights = sensor.view_q(candidates)
    ok = np.all(sensor.in_image(pixels, depths, spec.margin_px), axis=1)
    ok &= np.all((depths >= spec.min_depth) & (depths <= spec.max_depth), axis=1)
    ok &= heights >= spec.min_camera_height
    if spec.line_of_sight and ok.any():
        if sight is None:
            raise ValueError("this task tests the line of sight: give its SightLines")
        rows = np.flatnonzero(ok)
        ok[rows] = unoccluded_batch(sight, sensor, data, candidates[rows], LOS_CLEARANCE)
    return ok


def sample_viewable_batch(
    spec: TaskSpec,
    sensor: Sensor,
    sight: SightLines | None,
    data: mujoco.MjData,
    rng: np.random.Generator,
    low: np.ndarray,
    high: np.ndarray,
    max_rounds: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Viewable configurations for a batch of arms, arm i uniform within ``low[i]`` ..
    ``high[i]`` (M, joints; rad): each round draws one candidate per arm still pending
    and tests them together (``viewable_batch``). Returns the configurations (M, joints)
    and a mask (M,) of the arms served within ``max_rounds`` rounds (the rest are NaN)."""
    found = np.full(low.shape, np.nan)
    pending = np.arange(len(low))
    for _ in range(max_rounds):
        if len(pending) == 0:
            break
        candidates = rng.uniform(low[pending], high[pending])
        ok = viewable_batch(spec, sensor, sight, data, candidates)
        found[pending[ok]] = candidates[ok]
        pending = pending[~ok]
    return found, ~np.isnan(found[:, 0])


def sample_task_batch(
    spec: TaskSpec,
    sensor: Sensor,
    sight: SightLines | None,
    data: mujoco.MjData,
    rng: np.random.Generator,
    count: int,
    start_within_rad: float | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Seeded (initial, goal) configurations (count, joints; rad) for a batch of arms,
    batched as ``sample_viewable_batch`` and with the single env's rules: a viewable
    goal, a viewable start within ``start_within_rad`` of it; an arm whose start is not
    found in ``INIT_TRIES`` rounds draws a new goal, up to ``GOAL_DRAWS`` times. The same
    generator state gives the same batch; it is not the single env's task of any seed."""
    low_all, high_all = (np.tile(bound, (count, 1)) for bound in spec.bounds())
    q_init, q_goal = np.full(low_all.shape, np.nan), np.full(low_all.shape, np.nan)
    pending = np.arange(count)
    for _ in range(GOAL_DRAWS):
        goals, served = sample_viewable_batch(
            spec, sensor, sight, data, rng, low_all[pending], high_all[pending], GOAL_TRIES
        )
        if not served.all():
            break
        low, high = spec.bounds()
        active = list(spec.active)
        start_low, start_high = np.tile(low, (len(goals), 1)), np.tile(high, (len(goals), 1))
        if start_within_rad is not None:
            start_low[:, active] = np.maximum(low[active], goals[:, active] - start_within_rad)
            start_high[:, active] = np.minimum(high[active], goals[:, active] + start_within_rad)
        starts, started = sample_viewable_batch(
            spec, sensor, sight, data, rng, start_low, start_high, INIT_TRIES
        )
        q_goal[pending[started]], q_init[pending[started]] = goals[started], starts[started]
        pending = pending[~started]
        if len(pending) == 0:
            return q_init, q_goal
    raise RuntimeError(
        f"no viewable task for {len(pending)} of {count} arms (start_within_rad="
        f"{start_within_rad} rad, {GOAL_DRAWS} goals each)"
    )
