"""The pose-observable family (``pose_observable=True``: a wider marker frame, a nearer
fixed camera, tasks near it): its model, its tasks, what 1 px fixes of the hand's pose,
its validation; and the default tasks as they were (observations for a seed, pinned)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pkm_gym  # noqa: F401
from pkm_gym.assets import load_model, mjcf_dir
from pkm_gym.kinematics import geometric_jacobian
from pkm_gym.mjcf_builder import (
    POSE_MARKERS_IN_HAND,
    build_mjcf,
    compile_model,
    fixed_camera_eye,
    model_file_name,
)
from pkm_gym.robots import ROBOTS, STYLES
from pkm_gym.tasks import pose_max_depth

PUMA = "pkm_gym/Puma560EyeToHand-v0"
POSE = {"pose_observable": True}

# Pinned from the default envs before the pose-observable family was added: seed 0's
# reset observation and goal (rad), and the observation after one step of 0.5 on every
# joint. Within a float32 step (obs) and 1e-11 rad (q), so that any change shows.
PINNED = {
    "pkm_gym/Puma560EyeToHand-v0": (
        [-0.5578449964523315, 0.011987229809165001, -0.47009938955307007, 0.01876448653638363,
         -0.5112990140914917, -0.10395586490631104, -0.5763716697692871, 0.0006117543089203537,
         0.35029563307762146, -0.2656238377094269, -0.7247298955917358, -0.5864073038101196,
         0.8257206082344055, 0.6111811995506287, 1.0, 1.0, 1.0, 1.0],
        [0.7649383657108322, -2.6556508799921805, -0.5923149807129962, -1.8390929130818832,
         1.0935194245109925, 3.8324981172759847],
        [-0.5674498677253723, -0.004221788141876459, -0.4765606224536896, 0.002615817589685321,
         -0.5160608291625977, -0.12083102762699127, -0.5836215615272522, -0.020344991236925125,
         0.3592481017112732, -0.25501352548599243, -0.7141196131706238, -0.5761759281158447,
         0.8400445580482483, 0.6165661215782166, 1.0, 1.0, 1.0, 1.0],
    ),
    "pkm_gym/Js10EyeInHand-v0": (
        [-0.899467945098877, -0.6724667549133301, -0.8350529670715332, -0.48930492997169495,
         -0.7485536932945251, -0.6618093252182007, -0.8757043480873108, -0.6433135271072388,
         0.8089616298675537, 0.1931672841310501, -0.5746042728424072, 0.01200202014297247,
         -0.9695244431495667, 0.2725273370742798, 1.0, 1.0, 1.0, 1.0],
        [1.6154630625057194, -1.022331931506367, 0.2386682581829912, 0.5442581439769976,
         -2.4692483221167953, 2.676556904863949],
        [-0.813323974609375, -0.5683848857879639, -0.7613399028778076, -0.3964608609676361,
         -0.6723530888557434, -0.5563730001449585, -0.7921359539031982, -0.5421417355537415,
         0.8179141283035278, 0.20486029982566833, -0.5641868710517883, 0.017307184636592865,
         -0.9596458673477173, 0.2765062153339386, 1.0, 1.0, 1.0, 1.0],
    ),
}  # fmt: skip


@pytest.mark.parametrize("env_id", sorted(PINNED))
def test_default_env_observations_are_pinned(env_id: str) -> None:
    first, q_goal, after_step = PINNED[env_id]
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs["observation"], first, rtol=0.0, atol=1.2e-7)
    np.testing.assert_allclose(env.unwrapped.q_goal, q_goal, rtol=0.0, atol=1e-11)
    obs, *_ = env.step(np.full(6, 0.5, dtype=np.float32))
    np.testing.assert_allclose(obs["observation"], after_step, rtol=0.0, atol=1.2e-7)
    env.close()


def test_committed_variant_models_equal_the_generated_ones() -> None:
    for name, robot in ROBOTS.items():
        committed = (mjcf_dir() / model_file_name(name, pose_observable=True)).read_text()
        assert committed == build_mjcf(robot, STYLES[name], pose_observable=True), (
            f"{name}_pose.xml differs from the builder; run python -m pkm_gym.mjcf_builder"
        )


def test_the_variant_differs_in_the_markers_their_stalks_and_the_fixed_camera(robot) -> None:
    standard = load_model(robot.name)
    variant = compile_model(robot, STYLES[robot.name], pose_observable=True)
    markers = [standard.site(f"marker{i}").id for i in range(4)]
    fixed = standard.camera("fixed_cam").id
    np.testing.assert_allclose(variant.site_pos[markers], POSE_MARKERS_IN_HAND, atol=1e-12)
    np.testing.assert_allclose(
        variant.cam_pos[fixed], fixed_camera_eye(STYLES[robot.name], True), atol=1e-12
    )
    others = np.setdiff1d(np.arange(standard.nsite), markers)
    np.testing.assert_array_equal(variant.site_pos[others], standard.site_pos[others])
    np.testing.assert_array_equal(
        np.delete(variant.cam_pos, fixed, 0), np.delete(standard.cam_pos, fixed, 0)
    )
    np.testing.assert_array_equal(variant.cam_quat, standard.cam_quat)  # same line of sight
    moved = np.flatnonzero(np.any(variant.geom_size != standard.geom_size, axis=1))
    assert len(moved) == 4  # the four marker stalks
    for field in ("body_pos", "body_quat", "jnt_axis", "jnt_range", "actuator_gainprm"):
        np.testing.assert_array_equal(getattr(variant, field), getattr(standard, field))


def _worst_pose_error(env_id: str, seeds: range, **kwargs) -> tuple[np.ndarray, np.ndarray]:
    """Per seed, the largest hand position (m) and orientation (rad) error that an RMS
    feature error of 1 px allows at the goal, to first order: sqrt(k) times the spectral
    norms of the hand's geometric Jacobian times the feature Jacobian's pseudo-inverse."""
    env = gym.make(env_id, **kwargs)
    base = env.unwrapped
    position, orientation = [], []
    for seed in seeds:
        env.reset(seed=seed)
        q = base.q_goal
        hand_per_px = geometric_jacobian(base.robot, q) @ np.linalg.pinv(base.feature_jacobian(q))
        scale = np.sqrt(base.n_points)  # an RMS of 1 px over k points: a norm of sqrt(k) px
        position.append(scale * np.linalg.norm(hand_per_px[:3], 2))
        orientation.append(scale * np.linalg.norm(hand_per_px[3:], 2))
    env.close()
    return np.array(position), np.array(orientation)


def test_one_pixel_fixes_the_hand_to_a_centimetre_in_the_family() -> None:
    position, orientation = _worst_pose_error(PUMA, range(20), **POSE)
    assert position.max() < 0.02 and np.degrees(orientation.max()) < 2.0
    standard, _ = _worst_pose_error(PUMA, range(20))
    assert np.median(standard) > 0.1  # the default tasks: over 10 cm


@pytest.mark.parametrize("env_id", [PUMA, "pkm_gym/Js10EyeToHand-v0"])
def test_family_tasks_keep_every_marker_near_the_camera(env_id: str) -> None:
    env = gym.make(env_id, **POSE).unwrapped
    limit = pose_max_depth(env.robot)
    for seed in range(5):
        env.reset(seed=seed)
        for data in (env.data, env._goal_data):
            _, depths = env._model_features(data)
            assert depths.max() <= limit
    env.close()


def test_family_passes_the_gymnasium_checker_and_its_images_agree() -> None:
    env = gym.make(PUMA, **POSE)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
    image = gym.make(PUMA, features="image", **POSE).unwrapped
    errors = []
    for seed in range(3):
        image.reset(seed=seed)
        model_px, _ = image._model_features(image.data)
        errors.extend(np.linalg.norm(image.features_px.reshape(-1, 2) - model_px, axis=1))
    image.close()
    assert np.median(errors) < 0.5


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"camera": "eye_in_hand"}, "camera='eye_to_hand'"),
        ({"random_camera": True}, "use one of them"),
        ({"n_markers": 3}, "n_markers=3"),
    ],
)
def test_family_refuses_what_it_cannot_combine_with(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        gym.make(PUMA, **POSE, **kwargs)


@pytest.mark.parametrize("value", [1, "true", None])
def test_the_option_is_a_boolean(value: object) -> None:
    with pytest.raises(ValueError, match="pose_observable"):
        gym.make(PUMA, pose_observable=value)


def test_the_vector_env_refuses_the_family() -> None:
    with pytest.raises(ValueError, match="pose_observable"):
        gym.make_vec(PUMA, num_envs=2, vectorization_mode="vector_entry_point", **POSE)


def test_a_default_env_loads_the_standard_model() -> None:
    env = gym.make(PUMA).unwrapped
    standard = load_model("puma560")
    np.testing.assert_array_equal(env.model.site_pos, standard.site_pos)
    np.testing.assert_array_equal(env.model.cam_pos, standard.cam_pos)
    env.close()


def test_the_pose_suite_runs_the_family_beside_the_default_suites_names() -> None:
    from pkm_gym.benchmarks.harness.suites import get_suite

    pose = get_suite("pose")
    assert all(suite.env_kwargs["pose_observable"] is True for suite in pose)
    assert {(s.env_id, s.env_kwargs["n_joints"]) for s in pose} == {
        (f"pkm_gym/{arm}EyeToHand-v0", n) for arm in ("Puma560", "Js10") for n in (3, 6)
    }
    default = {suite.name for suite in get_suite("default")}
    assert not default & {suite.name for suite in pose}
    for suite in pose:
        suite.make_env().close()  # every entry's options are valid
