"""Seeded task sampling for one arm: joint configurations drawn uniformly within the
task's ranges until every tracked point is in view (and in sight), a goal and then a
start near it; ``draw_task`` takes the ones an env's reset options give instead."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from pkm_gym.sensor import Sensor
from pkm_gym.tasks.given import given_configuration
from pkm_gym.tasks.sight import pose, rim_points, unoccluded
from pkm_gym.tasks.spec import TaskSpec

# Task sampling: draws for a start near a sampled goal before that goal is replaced, and
# how many goals are tried; draws for a goal.
INIT_TRIES = 2_000
GOAL_DRAWS = 10
GOAL_TRIES = 20_000


def sample_viewed_configuration(
    sensor: Sensor,
    data: mujoco.MjData,
    rng: np.random.Generator,
    bounds: tuple[np.ndarray, np.ndarray],
    margin_px: float = 20.0,
    min_camera_height: float = 0.2,
    line_of_sight: bool = True,
    max_tries: int = 100_000,
    min_depth: float = 0.15,
    clearance: float = 0.02,
    disjoint_discs: bool = False,
    max_depth: float = np.inf,
) -> np.ndarray:
    """A joint configuration (rad), uniform within ``bounds`` (equal bounds hold a
    joint), at which ``sensor.in_view`` holds (depths ``min_depth`` to ``max_depth``
    m), the camera is at least
    ``min_camera_height`` m above the floor and, with ``line_of_sight``, no geom outside
    the sensor's hidden groups lies nearer than ``clearance`` m short of a point (and,
    with ``disjoint_discs``, ``Sensor.discs_apart`` holds and rays to four rim points of
    each disc are clear too). Leaves
    ``data`` at that configuration (kinematics and cameras updated). RuntimeError after
    ``max_tries`` rejected draws."""
    model = sensor.model
    low, high = bounds
    for _ in range(max_tries):
        q = rng.uniform(low, high)
        pose(model, data, q)
        origin = data.cam_xpos[sensor.cam_id]
        if origin[2] < min_camera_height:
            continue
        if not sensor.in_view(data, margin_px, min_depth, max_depth):
            continue
        if disjoint_discs and not sensor.discs_apart(data):
            continue
        points = data.site_xpos[sensor.site_ids]
        if disjoint_discs:  # the detector needs most of each disc: rays to its rim too
            points = np.vstack([points, *rim_points(origin, points, sensor)])
        hidden = sensor.points.hidden_groups
        if not line_of_sight or np.all(unoccluded(model, data, origin, points, clearance, hidden)):
            return q
    raise RuntimeError(
        f"no configuration of {sensor.robot.name} in {max_tries} draws keeps "
        f"{list(sensor.points.sites)} in view of {sensor.camera_name}"
    )


def sample_task(
    spec: TaskSpec,
    sensor: Sensor,
    data: mujoco.MjData,
    rng: np.random.Generator,
    start_within_rad: float | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Seeded initial and goal configurations (rad, all joints): a viewable goal, then a
    viewable start within ``start_within_rad`` per joint of it (anywhere when None). A
    goal around which no start is found is drawn again, up to ``GOAL_DRAWS`` times."""
    for _ in range(GOAL_DRAWS):
        q_goal = sample_goal(spec, sensor, data, rng)
        try:
            bounds = spec.bounds(q_goal, start_within_rad)
            return _draw(spec, sensor, data, rng, bounds, INIT_TRIES), q_goal
        except RuntimeError:
            continue
    raise RuntimeError(
        f"no start within start_within_rad={start_within_rad} rad of {GOAL_DRAWS} sampled "
        "goals keeps every feature in view"
    )


def sample_goal(
    spec: TaskSpec, sensor: Sensor, data: mujoco.MjData, rng: np.random.Generator
) -> np.ndarray:
    """A seeded viewable goal (rad, all joints) anywhere in the task's ranges."""
    return _draw(spec, sensor, data, rng, spec.bounds(), GOAL_TRIES)


def sample_start(
    spec: TaskSpec,
    sensor: Sensor,
    data: mujoco.MjData,
    rng: np.random.Generator,
    q_goal: np.ndarray,
    start_within_rad: float | None,
) -> np.ndarray:
    """A seeded viewable start (rad) within ``start_within_rad`` of a given goal."""
    try:
        return _draw(spec, sensor, data, rng, spec.bounds(q_goal, start_within_rad), INIT_TRIES)
    except RuntimeError:
        raise RuntimeError(
            f"no start within start_within_rad={start_within_rad} rad of the given goal "
            "keeps every feature in view"
        ) from None


def _draw(
    spec: TaskSpec,
    sensor: Sensor,
    data: mujoco.MjData,
    rng: np.random.Generator,
    bounds: tuple[np.ndarray, np.ndarray],
    max_tries: int,
) -> np.ndarray:
    """``sample_viewed_configuration`` within ``bounds`` with the task's view rules."""
    return sample_viewed_configuration(
        sensor,
        data,
        rng,
        bounds,
        spec.margin_px,
        spec.min_camera_height,
        spec.line_of_sight,
        max_tries,
        spec.min_depth,
        disjoint_discs=spec.disjoint_discs,
        max_depth=spec.max_depth,
    )


def draw_task(
    spec: TaskSpec,
    sensor: Sensor,
    data: mujoco.MjData,
    scratch: mujoco.MjData,
    rng: np.random.Generator,
    options: dict[str, Any],
    start_within_rad: float | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Initial and goal configurations (rad, all joints): those given in ``options``
    (``q_init``, ``q_goal``; checked by ``given_configuration``), the rest seeded."""
    given = {
        name: given_configuration(spec, sensor, scratch, name, options[name])
        for name in ("q_goal", "q_init")
        if name in options
    }
    if not given:
        return sample_task(spec, sensor, data, rng, start_within_rad)
    q_goal = given["q_goal"] if "q_goal" in given else sample_goal(spec, sensor, data, rng)
    if "q_init" in given:
        return given["q_init"], q_goal
    return sample_start(spec, sensor, data, rng, q_goal, start_within_rad), q_goal
