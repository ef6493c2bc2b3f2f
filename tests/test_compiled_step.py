"""The native vector env's compiled step (``pkm_gym.compiled.step``) against its numpy
path, side by side on every id and option the vector env batches, and its projection
against MuJoCo's own kinematics; the numpy fallback without numba."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.compiled import step as compiled_step
from pkm_gym.measurement import commanded_angles
from pkm_gym.registry import robot_view_ids

N = 8
STEPS = 60
ROBOT_VIEW_IDS = list(robot_view_ids())
PUMA = "pkm_gym/Puma560EyeToHand-v0"
PUMA_WRIST = "pkm_gym/Puma560EyeInHand-v0"
#: (id, options): every robot and view at 3 and 6 joints, the Panda's 7, the report's
#: 2-joint examples, and the options the vector env batches.
CASES = [
    *((env_id, {"n_joints": n}) for env_id in ROBOT_VIEW_IDS for n in (3, 6)),
    *((env_id, {"n_joints": 7}) for env_id in ROBOT_VIEW_IDS if "Panda" in env_id),
    ("pkm_gym/Puma560TwoDof-v0", {}),
    ("pkm_gym/Puma560FarLandmark-v0", {}),
    *(
        (env_id, options)
        for env_id in (PUMA, PUMA_WRIST)
        for options in (
            {"pixel_noise": 0.5},
            {"privileged_info": True},
            {"reward": "sparse", "terminate_on_success": False},
            {"reward": "log", "error_obs": True},
        )
    ),
    (PUMA, {"n_markers": 3, "image_size": (320, 240), "margin_px": 10.0}),
    (PUMA, {"start_within_rad": None, "success_px": 3.0}),
]

numba_only = pytest.mark.skipif(not compiled_step.available(), reason="needs numba (fast extra)")


def _vector(env_id: str, compiled: bool, **kwargs):
    return gym.make_vec(
        env_id,
        num_envs=N,
        vectorization_mode="vector_entry_point",
        compiled=compiled,
        **kwargs,
    )


def _same(mine, reference, key: str = "") -> None:
    """Equal to rounding: float32 to 1 ulp, float64 to 1e-9 (px, rad, px/rad), the rest
    exactly; dicts and object arrays of dicts entry by entry."""
    if isinstance(reference, tuple):  # a reset's or a step's outputs
        for part, (a, b) in enumerate(zip(mine, reference, strict=True)):
            _same(a, b, f"{key}[{part}]")
        return
    if isinstance(reference, dict):
        assert mine.keys() == reference.keys(), key
        for name, value in reference.items():
            _same(mine[name], value, f"{key}.{name}")
        return
    if isinstance(reference, np.ndarray) and reference.dtype == object:
        assert mine.shape == reference.shape, key
        for a, b in zip(mine, reference, strict=True):
            if isinstance(b, dict):
                _same(a, b, key)
            elif isinstance(b, np.ndarray):  # a dataclass of arrays never comes here
                np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-9, err_msg=key)
            else:
                assert a == b, key
        return
    reference = np.asarray(reference)
    mine = np.asarray(mine)
    assert mine.dtype == reference.dtype and mine.shape == reference.shape, key
    if reference.dtype == np.float32:
        np.testing.assert_array_max_ulp(mine, reference, maxulp=1)
    elif reference.dtype.kind == "f":
        np.testing.assert_allclose(mine, reference, rtol=0.0, atol=1e-9, err_msg=key)
    else:
        np.testing.assert_array_equal(mine, reference, err_msg=key)


def _side_by_side(env_id: str, seed, mode=AutoresetMode.NEXT_STEP, **kwargs) -> int:
    """Reset both paths with ``seed`` and step them with the same random actions past
    several autoresets; every output the same to rounding. Returns the episodes ended."""
    kwargs = {"max_episode_steps": 25, "autoreset_mode": mode, **kwargs}
    compiled, reference = _vector(env_id, True, **kwargs), _vector(env_id, False, **kwargs)
    assert compiled.unwrapped.compiled and not reference.unwrapped.compiled
    _same(compiled.reset(seed=seed), reference.reset(seed=seed))
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(STEPS):
        actions = rng.uniform(-1.0, 1.0, compiled.action_space.shape)
        mine, theirs = compiled.step(actions), reference.step(actions)
        _same(mine, theirs, "step")
        np.testing.assert_allclose(compiled.unwrapped.q, reference.unwrapped.q, atol=1e-12)
        ended += int(np.count_nonzero(mine[2] | mine[3]))
    return ended


@numba_only
@pytest.mark.parametrize(("env_id", "options"), CASES, ids=lambda c: str(c))
def test_the_compiled_step_equals_the_numpy_step(env_id, options) -> None:
    assert _side_by_side(env_id, 7, **options) >= N  # every arm restarted at least once


@numba_only
@pytest.mark.parametrize("pixel_noise", [0.0, 1.0])
def test_arms_seeded_one_by_one_draw_the_same_noise_on_both_paths(pixel_noise) -> None:
    # A list of seeds: each arm's noise from its own generator, drawn for the arms with
    # no point behind the camera only (the wrist camera loses its points).
    seeds = [100 + i for i in range(N)]
    assert _side_by_side(PUMA_WRIST, seeds, pixel_noise=pixel_noise, n_joints=3) >= N


@numba_only
@pytest.mark.parametrize("env_id", [PUMA, PUMA_WRIST])
def test_same_step_autoreset_is_the_same_on_both_paths(env_id) -> None:
    assert _side_by_side(env_id, 3, AutoresetMode.SAME_STEP, privileged_info=True) >= N


@numba_only
@pytest.mark.parametrize("env_id", [*ROBOT_VIEW_IDS, "pkm_gym/Puma560FarLandmark-v0"])
def test_the_compiled_projection_equals_mujoco_s_sites_and_camera(env_id) -> None:
    # Independent of the DH chain: MuJoCo's site and camera poses of the same q.
    vec = _vector(env_id, True).unwrapped
    sensor, model = vec.sensor, vec.model
    data = mujoco.MjData(model)
    low, high = np.array(vec.task.q_low), np.array(vec.task.q_high)
    q = np.random.default_rng(1).uniform(low, high, (300, len(low)))
    pixels, depths = vec._kernels.project(q)
    for row in range(len(q)):
        data.qpos[: len(low)] = q[row]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        expected, expected_depths = sensor.project_data(data)
        np.testing.assert_allclose(depths[row], expected_depths, rtol=0.0, atol=1e-12)
        front = expected_depths > 0.05  # m: pixels blow up at the camera plane
        np.testing.assert_allclose(pixels[row][front], expected[front], rtol=0.0, atol=1e-9)


@numba_only
@pytest.mark.parametrize("env_id", [env_id for env_id in ROBOT_VIEW_IDS if "EyeToHand" in env_id])
def test_the_compiled_frames_equal_the_numpy_chain(env_id) -> None:
    vec = _vector(env_id, True).unwrapped
    low, high = np.array(vec.task.q_low), np.array(vec.task.q_high)
    q = np.random.default_rng(4).uniform(low, high, (300, len(low)))
    expected = vec.sensor.chain_frames(q)
    np.testing.assert_allclose(vec._kernels.frames(q), expected, rtol=0.0, atol=1e-12)


@numba_only
def test_the_compiled_command_equals_commanded_angles_bit_for_bit() -> None:
    rng = np.random.default_rng(2)
    low, high = np.full(6, -1.0), np.full(6, 1.0)
    q = rng.uniform(-1.0, 1.0, (500, 7))  # a held seventh joint stays as it is
    actions = rng.uniform(-3.0, 3.0, (500, 6))  # clipped to [-1, 1]
    moving = rng.random(500) < 0.8
    steps = np.zeros(500, dtype=np.int64)
    expected, cut = commanded_angles(q[:, :6], actions, 0.3, low, high)
    moved = q.copy()
    limited = compiled_step.command(moved, actions, 0.3, low, high, moving, steps)
    np.testing.assert_array_equal(moved[moving, :6], expected[moving])
    np.testing.assert_array_equal(moved[~moving], q[~moving])
    np.testing.assert_array_equal(limited, moving & cut.any(axis=1))
    np.testing.assert_array_equal(steps, moving.astype(np.int64))
    assert limited.any() and not limited.all()


def test_without_numba_the_numpy_path_runs_and_compiled_true_is_refused(monkeypatch) -> None:
    monkeypatch.setattr(compiled_step, "numba", None)
    assert not compiled_step.available()
    vec = gym.make_vec(PUMA, num_envs=2, vectorization_mode="vector_entry_point")
    assert not vec.unwrapped.compiled
    vec.reset(seed=0)
    vec.step(np.zeros((2, 6)))
    with pytest.raises(ValueError, match="needs numba"):
        _vector(PUMA, True)


@pytest.mark.parametrize("bad", ["yes", 1, 0.0])
def test_compiled_takes_none_true_or_false_only(bad) -> None:
    with pytest.raises(ValueError, match="compiled="):
        _vector(PUMA, bad)


@pytest.mark.parametrize(
    "options", [{"pose_observable": True}, {"camera_jitter_m": 0.01, "camera_jitter_rad": 0.01}]
)
def test_options_the_step_does_not_batch_are_refused_on_either_path(options) -> None:
    # The pose-observable family and camera jitter change the camera or the model per
    # episode: the vector env sends them to Sync or Async, compiled or not.
    for compiled in (None, False):
        with pytest.raises(ValueError, match="vectorization_mode"):
            _vector(PUMA, compiled, **options)
