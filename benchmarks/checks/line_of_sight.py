"""The batched line of sight (``pkm_gym.tasks.line_of_sight``) against MuJoCo's own ray casts.

For each robot and each set of tracked points (the eye-to-hand markers, the board
landmarks and the far landmark seen from the wrist), configurations are drawn uniformly
within the joint limits; every ray from the camera to a point is cast with
``mujoco.mj_ray`` (``pkm_gym.tasks.unoccluded``, 0.02 m clearance) and decided by
``SightLines.check``. A disagreement is a ray the numpy test calls blocked or clear for
certain where mj_ray says the other; unsure rays (within ``GRAZING`` of grazing) are
counted apart: the tasks cast mj_ray for them.

``python -m pkm_gym.benchmarks.checks.line_of_sight --configurations 10000`` prints the
counts.
"""

from __future__ import annotations

import argparse
from typing import Any

import mujoco
import numpy as np

from pkm_gym.assets import load_model
from pkm_gym.kinematics import Robot
from pkm_gym.registry import get_view
from pkm_gym.robots import ROBOTS, get_robot
from pkm_gym.sensor import Sensor, tracked_points
from pkm_gym.tasks import pose, unoccluded
from pkm_gym.tasks.line_of_sight import GRAZING, SightLines

CLEARANCE = 0.02  # m, as the tasks cast
#: (camera, points, landmarks): the tracked point sets whose line of sight tasks test.
POINT_SETS = (("eye_to_hand", 4, "board"), ("eye_in_hand", 4, "board"), ("eye_in_hand", 1, "far"))


def sight_case(
    robot_name: str, camera: str, n_points: int, landmarks: str
) -> tuple[Robot, mujoco.MjModel, Sensor, mujoco.MjData]:
    """The robot, its model, the sensor of ``camera`` tracking ``n_points`` points
    (``landmarks``, eye-in-hand) in a 640x480 image, and MjData posed at zero with the
    camera fixed: what each line-of-sight check casts from."""
    robot, view = get_robot(robot_name), get_view(camera)
    model = load_model(robot.name)
    points = tracked_points(view, n_points, landmarks)
    sensor = Sensor(robot, model, view, points, (640, 480))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    sensor.fix_camera(data)
    return robot, model, sensor, data


def compare_with_mujoco(
    robot_name: str, camera: str, n_points: int, landmarks: str, count: int, seed: int
) -> dict[str, Any]:
    """Rays of ``count`` uniform configurations: how many mj_ray finds blocked, how many
    the numpy test leaves unsure, and its disagreements with mj_ray on the others."""
    robot, model, sensor, data = sight_case(robot_name, camera, n_points, landmarks)
    points = sensor.points
    sight = SightLines(robot, model, points.hidden_groups)
    q = np.random.default_rng(seed).uniform(robot.q_min, robot.q_max, (count, robot.n_joints))
    origins = np.empty((count, 3))
    targets = np.empty((count, points.count, 3))
    truth = np.empty((count, points.count), dtype=bool)
    for i, row in enumerate(q):
        pose(model, data, row)
        origins[i] = data.cam_xpos[sensor.cam_id]
        targets[i] = data.site_xpos[sensor.site_ids]
        truth[i] = ~unoccluded(model, data, origins[i], targets[i], CLEARANCE, points.hidden_groups)
    verdict = sight.check(sight.frames(q), origins, targets, CLEARANCE)
    certain = ~verdict.unsure
    return {
        "robot": robot_name,
        "points": f"{camera} {landmarks if camera == 'eye_in_hand' else 'markers'} x{n_points}",
        "configurations": count,
        "rays": truth.size,
        "blocked": int(truth.sum()),
        "unsure": int(verdict.unsure.sum()),
        "disagreements": int((verdict.blocked != truth)[certain].sum()),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--configurations", type=int, default=10_000, help="per point set")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(f"unsure margin (GRAZING): {GRAZING:g} m")
    print("| robot | points | configurations | rays | blocked (mj_ray) | unsure | disagreements |")
    print("|---|---|---|---|---|---|---|")
    total = 0
    for robot in sorted(ROBOTS):
        for camera, n_points, landmarks in POINT_SETS:
            row = compare_with_mujoco(
                robot, camera, n_points, landmarks, args.configurations, args.seed
            )
            total += row["disagreements"]
            print(
                f"| {row['robot']} | {row['points']} | {row['configurations']:,} | "
                f"{row['rays']:,} | {row['blocked']:,} | {row['unsure']} | "
                f"{row['disagreements']} |"
            )
    print(f"disagreements in all: {total}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
