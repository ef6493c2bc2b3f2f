"""Measurements behind design choices in the code, each printed with what it supports:
``python -m pkm_gym.benchmarks.checks.design_checks``. Their figures live in
``docs/design-checks.md`` beside this command, not in docstrings."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.kinematics import geometric_jacobian
from pkm_gym.registry import EYE_IN_HAND, env_id
from pkm_gym.robots import ROBOTS, get_style
from pkm_gym.tasks import unoccluded


def wrist_bent_view_share(
    robot_name: str, held_q: tuple[float, ...], draws: int = 3000, seed: int = 0
) -> float:
    """Share of uniform arm poses (J1..J3 in their ranges, the other joints at
    ``held_q``, rad) from which the wrist camera sees all four board landmarks as the
    3-joint eye-in-hand task asks (margin, depth, camera height, line of sight)."""
    env = gym.make(env_id(ROBOTS[robot_name], EYE_IN_HAND), n_joints=3).unwrapped
    spec, sensor, data = env.task, env.sensor, mujoco.MjData(env.model)
    rng = np.random.default_rng(seed)
    low, high = env.robot.q_min, env.robot.q_max
    seen = 0
    for _ in range(draws):
        q = np.array(held_q, dtype=float)
        q[:3] = rng.uniform(low[:3], high[:3])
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


def with_j5(held_q: tuple[float, ...], j5: float) -> tuple[float, ...]:
    """``held_q`` with J5 at ``j5`` rad."""
    return (*held_q[:4], j5, *held_q[5:])


def panda_six_joint_conditioning(draws: int = 5000, seed: int = 0) -> dict[str, float]:
    """Share of uniform Panda poses at which the geometric Jacobian (m/rad over rad/rad)
    of six of its joints has its smallest singular value under 0.01: J1..J6 (J7 held,
    what ``n_joints=6`` does) and J3 held instead; the 6-joint PUMA 560 for scale."""
    rng = np.random.default_rng(seed)
    shares = {}
    for label, robot, columns in (
        ("Panda J1..J6", ROBOTS["panda"], [0, 1, 2, 3, 4, 5]),
        ("Panda J3 held", ROBOTS["panda"], [0, 1, 3, 4, 5, 6]),
        ("PUMA 560", ROBOTS["puma560"], [0, 1, 2, 3, 4, 5]),
    ):
        q = rng.uniform(robot.q_min, robot.q_max, (draws, robot.n_joints))
        smallest = [
            np.linalg.svd(geometric_jacobian(robot, row)[:, columns], compute_uv=False)[-1]
            for row in q
        ]
        shares[label] = float(np.mean(np.array(smallest) < 0.01))
    return shares


def main() -> None:
    for name, robot in ROBOTS.items():
        held = gym.make(env_id(robot, EYE_IN_HAND), n_joints=3).unwrapped.task.held_q
        if get_style(name).wrist_bent_q is None:  # the PUMA's rule: J5 = 90 deg
            bent, straight = (
                wrist_bent_view_share(name, with_j5(held, j5)) for j5 in (np.pi / 2, 0.0)
            )
            print(
                f"{name}: all four landmarks in view from {bent:.2%} of 3-joint arm poses "
                f"with J5 = 90 deg, {straight:.2%} with J5 = 0 (3000 draws each)"
            )
            continue
        own = wrist_bent_view_share(name, held)
        rule = wrist_bent_view_share(
            name, with_j5(get_style(name).held_q or (0.0,) * robot.n_joints, np.pi / 2)
        )
        angles = ", ".join(f"{np.degrees(v):.0f}" for v in held[3:])
        print(
            f"{name}: all four landmarks in view from {own:.2%} of 3-joint arm poses with "
            f"J4.. = ({angles}) deg, the arm's own held pose, {rule:.2%} with the PUMA's "
            "rule (J5 = 90 deg, the rest as held) (3000 draws each)"
        )
    for label, share in panda_six_joint_conditioning().items():
        print(f"{label}: smallest singular value of J under 0.01 at {share:.1%} of poses")


if __name__ == "__main__":
    main()
