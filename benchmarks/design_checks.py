"""Measurements behind design choices in the code, each printed with what it supports:
``python -m pkm_gym.benchmarks.design_checks``. Their figures live in
``docs/design-checks.md`` beside this command, not in docstrings."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.registry import EYE_IN_HAND, env_id
from pkm_gym.robots import ROBOTS
from pkm_gym.tasks import unoccluded


def wrist_bent_view_share(robot_name: str, j5: float, draws: int = 3000, seed: int = 0) -> float:
    """Share of uniform arm poses (J1..J3 in their ranges, J4 = J6 = 0, J5 = ``j5`` rad)
    from which the wrist camera sees all four board landmarks as the 3-joint eye-in-hand
    task asks (margin, depth, camera height, line of sight)."""
    env = gym.make(env_id(ROBOTS[robot_name], EYE_IN_HAND), n_joints=3).unwrapped
    spec, sensor, data = env.task, env.sensor, mujoco.MjData(env.model)
    rng = np.random.default_rng(seed)
    low, high = env.robot.q_min, env.robot.q_max
    seen = 0
    for _ in range(draws):
        q = np.zeros(6)
        q[:3] = rng.uniform(low[:3], high[:3])
        q[4] = j5
        data.qpos[:] = q
        mujoco.mj_kinematics(env.model, data)
        mujoco.mj_camlight(env.model, data)
        origin = data.cam_xpos[sensor.cam_id]
        if origin[2] < spec.min_camera_height:
            continue
        if not sensor.in_view(data, spec.margin_px, spec.min_depth):
            continue
        points = data.site_xpos[sensor.site_ids]
        seen += bool(
            np.all(unoccluded(env.model, data, origin, points, 0.02, sensor.points.hidden_groups))
        )
    return seen / draws


def main() -> None:
    for name in ROBOTS:
        bent, straight = (wrist_bent_view_share(name, j5) for j5 in (np.pi / 2, 0.0))
        print(
            f"{name}: all four landmarks in view from {bent:.2%} of 3-joint arm poses with "
            f"J5 = 90 deg, {straight:.2%} with J5 = 0 (3000 draws each)"
        )


if __name__ == "__main__":
    main()
