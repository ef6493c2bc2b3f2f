"""A third 6R arm, defined only here, gets models, env ids and the controllers for free:
registered with ``pkm_gym.register_robot``, its scene is compiled in memory (it has no
committed MJCF), both env ids make envs that pass Gymnasium's and Stable-Baselines3's
checks, MuJoCo's site poses equal its DH forward kinematics, seeded resets repeat, and
the PKM controller drives it."""

from __future__ import annotations

import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import random_configurations
from gymnasium.utils.env_checker import check_env

import pkm_gym
from pkm_gym import controllers
from pkm_gym.assets import load_model, model_path
from pkm_gym.kinematics import DEG, DHLink, Robot, forward_kinematics, z_offset
from pkm_gym.robots import ROBOTS, STYLES
from pkm_gym.robots.puma560 import PUMA_ARMATURE
from pkm_gym.robots.style import ArmStyle, LinkLook

# ABB IRB 140. a, d, alpha: standard DH table of Corke's IRB140 (Robotics Toolbox for
# Python, models/DH/IRB140.py), in m and deg; no joint offsets (DHLink has none, so this
# arm's zero pose is not ABB's: fine for a test arm). Joint ranges, deg: the same model's
# qlim, which it takes from ABB's IRB 140 data sheet (axis 1 +-180, 2 +-100,
# 3 -220..60, 4 +-200, 5 +-120, 6 +-400), in its zero-offset joint variables.
IRB140_A = (0.07, 0.36, 0.0, 0.0, 0.0, 0.0)
IRB140_D = (0.352, 0.0, 0.0, 0.38, 0.0, 0.065)
IRB140_ALPHA_DEG = (-90.0, 0.0, -90.0, 90.0, -90.0, 0.0)
IRB140_RANGES_DEG = ((-180, 180), (-100, 100), (-220, 60), (-200, 200), (-120, 120), (-400, 400))

IRB140 = Robot(
    name="irb140",
    title="ABB IRB 140",
    title_id="Irb140",
    links=tuple(
        DHLink(a=a, alpha=alpha * DEG, d=d, q_min=low * DEG, q_max=high * DEG)
        for a, d, alpha, (low, high) in zip(
            IRB140_A, IRB140_D, IRB140_ALPHA_DEG, IRB140_RANGES_DEG, strict=True
        )
    ),
    # Frame 0 on the floor: d1 = 0.352 m is the shoulder height above the base.
    base_in_world=z_offset(0.0),
    source="Corke's IRB140 (Robotics Toolbox for Python); ranges from ABB's data sheet.",
)

# Looks, gains and placements chosen for the test; no masses (MuJoCo derives them from
# the shapes); armature borrowed from the PUMA 560. The fixed camera sees all four hand
# markers at about 98 % of uniform poses; the board lies within the wrist camera's reach.
IRB140_STYLE = ArmStyle(
    arm_rgba=(0.93, 0.5, 0.2, 1.0),
    accent_rgba=(0.25, 0.25, 0.27, 1.0),
    pedestal_radius=0.12,
    pedestal_top=-0.15,  # a 0.15 m base drum above frame 0 (on the floor)
    links=(
        LinkLook(0.1, 0.15, 0.4, 0.06),
        LinkLook(0.075, -0.08, 0.08, 0.055),
        LinkLook(0.06, -0.06, 0.06, 0.0),
        LinkLook(0.05, 0.0, 0.2, 0.04),
        LinkLook(0.035, -0.04, 0.04, 0.0),
        LinkLook(0.03, 0.0, 0.02, 0.025),
    ),
    inertials=None,
    armature=PUMA_ARMATURE,
    kp=(1500.0, 3000.0, 1000.0, 100.0, 100.0, 100.0),
    damping=(140.0, 250.0, 70.0, 9.0, 9.0, 9.0),
    fixed_camera_eye=(1.7, -1.6, 1.4),
    fixed_camera_target=(0.15, 0.1, 0.45),
    board_centre=(0.45, 0.1, 0.0),
    notes="Test arm: shapes, gains and placements chosen; masses from the shapes.",
)
IDS = ("pkm_gym/Irb140EyeToHand-v0", "pkm_gym/Irb140EyeInHand-v0")


@pytest.fixture(scope="module", autouse=True)
def registered():
    """The IRB 140 registered for this module's tests, and forgotten after them."""
    assert pkm_gym.register_robot(IRB140, IRB140_STYLE) == IDS
    yield
    for env_id in IDS:
        del gym.registry[env_id]
    del ROBOTS[IRB140.name], STYLES[IRB140.name]


def test_model_is_compiled_in_memory_with_the_named_parts() -> None:
    assert not model_path(IRB140.name).exists()
    model = load_model(IRB140.name)
    for kind, names in (
        (mujoco.mjtObj.mjOBJ_SITE, [f"marker{i}" for i in range(4)] + ["ee", "landmark_far"]),
        (mujoco.mjtObj.mjOBJ_SITE, [f"landmark{i}" for i in range(4)]),
        (mujoco.mjtObj.mjOBJ_CAMERA, ["fixed_cam", "wrist_cam", "scene_cam"]),
    ):
        for name in names:
            assert mujoco.mj_name2id(model, kind, name) >= 0, name
    limits = np.column_stack([IRB140.q_min, IRB140.q_max])
    np.testing.assert_allclose(model.jnt_range, limits, rtol=0, atol=1e-11)  # 12 digits
    assert all(model.body(f"link{i}").mass[0] > 0 for i in range(1, 7))  # from the shapes


def test_mujoco_site_poses_equal_dh_forward_kinematics() -> None:
    model = load_model(IRB140.name)
    data = mujoco.MjData(model)
    site_ids = [model.site(f"frame{i}").id for i in range(7)]
    worst_position = worst_rotation = 0.0
    for q in random_configurations(IRB140, 300, seed=11):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        frames = IRB140.base_in_world @ forward_kinematics(IRB140, q)
        worst_position = max(
            worst_position, np.abs(data.site_xpos[site_ids] - frames[:, :3, 3]).max()
        )
        rotations = data.site_xmat[site_ids].reshape(-1, 3, 3)
        worst_rotation = max(worst_rotation, np.abs(rotations - frames[:, :3, :3]).max())
    assert worst_position < 1e-12
    assert worst_rotation < 1e-12


@pytest.mark.parametrize("env_id", IDS)
def test_env_checkers_pass(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    for n_joints in (3, 6):
        env = gym.make(env_id, n_joints=n_joints)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped, skip_render_check=True)
            sb3_check_env(env.unwrapped, warn=True, skip_render_check=True)
        env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_reset_is_reproducible(env_id: str) -> None:
    first, second = gym.make(env_id), gym.make(env_id)
    obs_a, info_a = first.reset(seed=7)
    obs_b, info_b = second.reset(seed=7)
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
    np.testing.assert_array_equal(info_a["features_px"], info_b["features_px"])
    obs_c, _ = first.reset(seed=8)
    assert not np.array_equal(obs_a["desired_goal"], obs_c["desired_goal"])


@pytest.mark.parametrize("env_id", IDS)
def test_pkm_controller_acts_within_the_action_space(env_id: str) -> None:
    env = gym.make(env_id)
    controller = controllers.make("pkm", env)
    obs, info = env.reset(seed=1)
    controller.reset(obs, info)
    for _ in range(20):
        action = controller.act(obs, info)
        assert action.shape == env.action_space.shape
        assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break


@pytest.mark.parametrize("env_id", IDS)
def test_pkm_solves_easy_three_joint_tasks(env_id: str) -> None:
    env = gym.make(env_id, n_joints=3, start_within_rad=0.3)
    controller = controllers.make("pkm", env)
    results = []
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        start_px = info["rms_px"]
        controller.reset(obs, info)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(controller.act(obs, info))
        results.append((seed, start_px, info["rms_px"], info["is_success"]))
    assert min(start_px for _, start_px, _, _ in results) > 5.0  # not solved at the start
    assert sum(success for *_, success in results) == 3, results
