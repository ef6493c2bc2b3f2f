"""The native vector env beside ``gymnasium.vector.SyncVectorEnv`` over the same ids:
info layouts, autoreset modes, seeds, reset masks and options, attribute access, and
the deliberate differences its module doc lists; and the single env under Gymnasium's
determinism, pickle and spec checks."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.vector import AutoresetMode

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.envs.camera.camera_pose import CameraPose
from pkm_gym.envs.vector.vector_env import PER_ARM, SHARED

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"


def _native(num_envs: int = 3, **kwargs) -> gym.vector.VectorEnv:
    return gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )


def test_a_batch_seed_draws_the_tasks_it_always_drew() -> None:
    # Pinned from the batch sampling as it stood before the Sync parity work: one seed,
    # one generator for the batch, next-step autoreset after 4 steps (rad). The reset's
    # tasks are those pinned then; the autoresets' come from the task bank (task_bank.py:
    # the same viewable goals in draw order, where sample_task_batch served arms in turn).
    vec = _native(n_joints=3, max_episode_steps=4).unwrapped
    vec.reset(seed=11)
    goals = [vec.q_goal[:, :3].copy()]
    for step in range(10):
        vec.step(np.zeros((3, 3)))
        if step in (4, 9):
            goals.append(vec.q_goal[:, :3].copy())
    pinned = [
        [
            [-0.819467799892, -1.13916362581, 0.323432767784],
            [-2.399224110377, -3.315445487897, 3.68349438968],
            [0.909486619228, -2.629628587392, -0.135238937174],
        ],
        [
            [2.785838632424, -3.248334432685, 0.365906524821],
            [-2.311296855438, -1.280974852151, 3.75448339677],
            [1.711268379681, -0.706663235074, -0.107142890007],
        ],
        [
            [-0.474112514875, -1.319907632771, 2.387671622908],
            [-0.89314856766, -0.393432174273, 1.027899469883],
            [1.366543874519, -1.289947771235, 2.904127288594],
        ],
    ]
    np.testing.assert_allclose(goals, pinned, rtol=0.0, atol=1e-11)
    first_starts = [
        [-0.257358153095, -0.284158431579, -0.377096884641],
        [-2.185044734165, -3.420450487508, 3.611775561302],
        [-0.041341165842, -1.951378890646, -0.015923640315],
    ]
    again = _native(n_joints=3).unwrapped
    again.reset(seed=11)
    np.testing.assert_allclose(again.q_start[:, :3], first_starts, rtol=0.0, atol=1e-11)
    np.testing.assert_allclose(again.q_goal[:, :3], pinned[0], rtol=0.0, atol=1e-11)


# ----- beside SyncVectorEnv ----------------------------------------------------------
N = 3
PAIR_ID = "pkm_gym/Puma560EyeInHand-v0"  # the wrist camera loses points: failures too
KWARGS = {"n_joints": 3, "max_episode_steps": 12}


def _pair(mode: AutoresetMode = AutoresetMode.NEXT_STEP, **kwargs):
    """The native vector env and a SyncVectorEnv of the same id and options."""
    kwargs = {**KWARGS, **kwargs}
    native = gym.make_vec(
        PAIR_ID, num_envs=N, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs
    )
    sync = gym.make_vec(
        PAIR_ID,
        num_envs=N,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **kwargs,
    )
    return native, sync


def _actions(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, (N, 3))


def _same_info(native: dict, sync: dict) -> None:
    """The same keys and ``_key`` masks as Sync's info, each entry of the same type,
    dtype and shape, and equal where its mask holds (Sync leaves the rest zero); nested
    dicts (``final_info``) likewise."""
    assert native.keys() == sync.keys()
    for key, value in sync.items():
        if key.startswith("_"):
            continue
        mask, mine = sync[f"_{key}"], native[key]
        np.testing.assert_array_equal(native[f"_{key}"], mask)
        if isinstance(value, dict):
            _same_info(mine, value)
            continue
        assert type(mine) is type(value) and mine.dtype == value.dtype, key
        assert mine.shape == value.shape, key
        assert data_equivalence(mine[mask], value[mask]), key


def _same_step(native_out: tuple, sync_out: tuple) -> None:
    obs, rewards, terminated, truncated, info = native_out
    assert data_equivalence(obs, sync_out[0])
    np.testing.assert_allclose(rewards, sync_out[1], rtol=0.0, atol=1e-9)
    assert rewards.dtype == sync_out[1].dtype
    np.testing.assert_array_equal(terminated, sync_out[2])
    np.testing.assert_array_equal(truncated, sync_out[3])
    _same_info(info, sync_out[4])


@pytest.mark.parametrize("pixel_noise", [0.0, 0.5])
def test_a_list_of_seeds_runs_each_arm_through_the_sync_episodes_of_its_seed(
    pixel_noise,
) -> None:
    native, sync = _pair(pixel_noise=pixel_noise, max_step=0.2)  # some leave the image
    seeds = [5, 6, 7]
    native_reset, sync_reset = native.reset(seed=seeds), sync.reset(seed=seeds)
    assert data_equivalence(native_reset, sync_reset)
    rng = np.random.default_rng(0)
    ended = hidden = 0
    for _ in range(40):  # episodes of 12 steps or fewer: autoresets on every arm
        actions = _actions(rng)
        native_out, sync_out = native.step(actions), sync.step(actions)
        _same_step(native_out, sync_out)
        ended += int((native_out[2] | native_out[3]).sum())
        hidden += int(native_out[4]["hidden"].sum())
    assert ended >= 2 * N and hidden > 0  # the arms restarted, and some left the image
    np.testing.assert_array_equal(np.array(native.get_attr("q_goal")), sync.get_attr("q_goal"))


def test_none_seeds_keep_each_generator_and_stay_reproducible() -> None:
    native, sync = _pair()
    again, _ = _pair()
    native.reset(seed=1)
    again.reset(seed=1)
    mixed = [5, None, 7]
    first = native.reset(seed=mixed)
    assert data_equivalence(first, again.reset(seed=mixed), exact=True)  # arm 1: spawned
    sync_obs, _ = sync.reset(seed=[5, 6, 7])
    for arm in (0, 2):
        np.testing.assert_array_equal(first[0]["desired_goal"][arm], sync_obs["desired_goal"][arm])
    native.reset(seed=[5, 6, 7])
    keep = [None, 6, None]  # arms 0 and 2 draw their second tasks, arm 1 starts over
    assert data_equivalence(native.reset(seed=keep), sync.reset(seed=keep))


def test_one_integer_seeds_the_batch_not_each_env_as_sync_does() -> None:
    # Deliberate: one generator for the batch (tasks drawn in bulk); Sync seeds env i
    # with seed + i, which the native env gives for a list of those seeds.
    native, sync = _pair()
    batch, _ = native.reset(seed=5)
    sync_obs, _ = sync.reset(seed=5)
    assert not np.array_equal(batch["desired_goal"], sync_obs["desired_goal"])
    listed, _ = native.reset(seed=[5, 6, 7])
    np.testing.assert_array_equal(listed["desired_goal"], sync_obs["desired_goal"])


def test_same_step_autoreset_lays_out_final_obs_and_final_info_as_sync() -> None:
    native, sync = _pair(AutoresetMode.SAME_STEP)
    native.reset(seed=[1, 2, 3])
    sync.reset(seed=[1, 2, 3])
    rng = np.random.default_rng(2)
    finishes = 0
    for _ in range(40):
        actions = _actions(rng)
        native_out, sync_out = native.step(actions), sync.step(actions)
        assert data_equivalence(native_out[0], sync_out[0])  # new episodes' first obs
        info, sync_info = native_out[4], sync_out[4]
        done = native_out[2] | native_out[3]
        if not done.any():
            assert "final_obs" not in info and "final_obs" not in sync_info
            _same_info(info, sync_info)
            continue
        finishes += 1
        final_obs = info.pop("final_obs")
        assert final_obs.dtype == object and final_obs.shape == (N,)
        assert data_equivalence(final_obs, sync_info.pop("final_obs"))
        for arm in range(N):
            if done[arm]:
                assert final_obs[arm] in native.single_observation_space
            else:
                assert final_obs[arm] is None
        assert "final_obs" not in info["final_info"]
        np.testing.assert_array_equal(info["_final_obs"], done)
        np.testing.assert_array_equal(info["final_info"]["_rms_px"], done)
        _same_info(info, sync_info)  # reset info where done, final_info beside it
    assert finishes >= 2


def test_disabled_autoreset_waits_for_a_masked_reset() -> None:
    native, sync = _pair(AutoresetMode.DISABLED)
    assert native.metadata["autoreset_mode"] == AutoresetMode.DISABLED
    native.reset(seed=[1, 2, 3])
    sync.reset(seed=[1, 2, 3])
    rng = np.random.default_rng(3)
    resets = 0
    for _ in range(40):
        actions = _actions(rng)
        native_out, sync_out = native.step(actions), sync.step(actions)
        _same_step(native_out, sync_out)
        done = native_out[2] | native_out[3]
        if done.any():
            # Deliberate: ResetNeeded naming the arms, where Sync asserts.
            with pytest.raises(ResetNeeded, match="reset_mask"):
                native.step(actions)
            with pytest.raises(AssertionError):
                copy.deepcopy(sync).step(actions)
            native_obs, native_info = native.reset(options={"reset_mask": done})
            sync_obs, sync_info = sync.reset(options={"reset_mask": done})
            assert data_equivalence(native_obs, sync_obs)  # the others kept theirs
            np.testing.assert_array_equal(native_info["_features_px"], done)
            _same_info(native_info, sync_info)
            resets += 1
    assert resets >= 2


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_make_vec_takes_the_autoreset_mode_as_a_keyword(mode) -> None:
    for given in (mode, mode.value):
        assert _native(autoreset_mode=given).metadata["autoreset_mode"] == mode
    # Gymnasium's make_vec refuses vector_kwargs for a vector entry point before it makes
    # the env (its own rule); Sync takes them.
    with pytest.raises(gym.error.Error, match="vector_kwargs"):
        gym.make_vec(
            ENV_ID,
            num_envs=N,
            vectorization_mode="vector_entry_point",
            vector_kwargs={"autoreset_mode": mode},
        )


def test_reset_masks_are_checked_as_sync_checks_them() -> None:
    native, sync = _pair()
    native.reset(seed=0)
    sync.reset(seed=0)
    for bad, error in (
        ([True, False, True], TypeError),
        (np.array([1, 0, 1]), TypeError),
        (np.array([1.0, 0.0, 1.0]), TypeError),
        (np.ones(N + 1, dtype=bool), ValueError),
        (np.ones((N, 1), dtype=bool), ValueError),
    ):
        for env in (native, sync):
            with pytest.raises(error, match="reset_mask"):
                env.reset(options={"reset_mask": bad})


def test_an_all_false_reset_mask_resets_nothing() -> None:
    # Deliberate: Sync raises ValueError; here a Disabled loop may pass the done mask
    # every step.
    native, sync = _pair(pixel_noise=0.5)
    twin, _ = _pair(pixel_noise=0.5)
    obs, _ = native.reset(seed=4)
    twin.reset(seed=4)
    sync.reset(seed=4)
    none = np.zeros(N, dtype=bool)
    with pytest.raises(ValueError, match="at least one True"):
        sync.reset(options={"reset_mask": none})
    rng = np.random.default_rng(5)
    actions = _actions(rng)
    stepped, twin_stepped = native.step(actions), twin.step(actions)
    again, info = native.reset(seed=9, options={"reset_mask": none})
    assert data_equivalence(again, stepped[0], exact=True)
    assert not any(value.any() for key, value in info.items() if key.startswith("_"))
    for _ in range(30):  # no generator moved, none was seeded: the same later episodes
        actions = _actions(rng)
        assert data_equivalence(native.step(actions), twin.step(actions), exact=True)
    assert obs is not None and twin_stepped is not None


def test_one_configuration_is_given_to_every_arm_as_sync_gives_it() -> None:
    native, sync = _pair()
    base = native.unwrapped
    base.reset(seed=[1, 2, 3])
    q_init, q_goal = base.q_start[0, :3].copy(), base.q_goal[0, :3].copy()
    options = {"q_init": q_init, "q_goal": q_goal}
    native_reset = native.reset(options=options)
    assert data_equivalence(native_reset, sync.reset(options=options))
    np.testing.assert_array_equal(base.q_goal[:, :3], np.tile(q_goal, (N, 1)))
    rows = {"q_init": np.tile(q_init, (N, 1)), "q_goal": np.tile(q_goal, (N, 1))}
    assert data_equivalence(native.reset(options=rows), native_reset, exact=True)


def test_call_get_attr_and_set_attr_reach_what_sync_reaches() -> None:
    native, sync = _pair()
    native.reset(seed=[1, 2, 3])
    sync.reset(seed=[1, 2, 3])
    for name in PER_ARM + SHARED:
        if name in ("options", "compute_reward"):
            continue
        mine, theirs = native.get_attr(name), sync.get_attr(name)
        assert isinstance(mine, tuple) and len(mine) == N
        assert data_equivalence(mine, theirs), name
    assert native.get_attr("options") == tuple(env.unwrapped.options for env in sync.envs)
    obs, _ = native.reset(seed=[1, 2, 3])
    args = (obs["achieved_goal"], obs["desired_goal"], None)
    assert data_equivalence(
        native.call("compute_reward", *args), sync.call("compute_reward", *args)
    )
    native.set_attr("max_step", 0.02)
    sync.set_attr("max_step", 0.02)
    assert native.get_attr("max_step") == sync.get_attr("max_step") == (0.02,) * N
    rng = np.random.default_rng(6)
    for _ in range(5):
        actions = _actions(rng)
        _same_step(native.step(actions), sync.step(actions))
    native.set_attr("max_step", [0.03] * N)
    assert native.unwrapped.options.max_step == 0.03
    for env in (native, sync):
        with pytest.raises(ValueError, match="length"):
            env.set_attr("max_step", [0.03] * (N - 1))
    # Deliberate: the arms share their options, and only SETTABLE ones change.
    with pytest.raises(ValueError, match="one value"):
        native.set_attr("max_step", [0.01, 0.02, 0.03])
    with pytest.raises(AttributeError, match="max_step"):
        native.set_attr("success_px", 2.0)
    with pytest.raises(ValueError, match="max_step"):
        native.set_attr("max_step", -1.0)
    with pytest.raises(AttributeError, match="q_goal"):
        native.get_attr("no_such_attribute")


def test_step_before_reset_raises_reset_needed_as_sync() -> None:
    native, sync = _pair()
    actions = np.zeros((N, 3))
    for env in (native, sync):
        with pytest.raises(ResetNeeded):
            env.step(actions)


# ----- the single env under Gymnasium's own checks ------------------------------------
PRIVILEGED = {"n_joints": 3, "privileged_info": True, "random_camera": True}


def test_gymnasium_checks_pass_with_privileged_info() -> None:
    env = gym.make(ENV_ID, **PRIVILEGED)
    check_env(env.unwrapped, skip_render_check=True)
    first, second = env.reset(seed=3), env.reset(seed=3)
    assert isinstance(first[1]["privileged_nominal_camera"], CameraPose)
    assert data_equivalence(first, second, exact=True)
    assert not data_equivalence(first, env.reset(seed=4))


def _continues(env: gym.Env, copies: list[gym.Env], rng: np.random.Generator) -> None:
    """``copies`` step (and reset) exactly as ``env`` does, through episode ends."""
    for _ in range(40):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        out = env.step(action)
        for other in copies:
            assert data_equivalence(other.step(action), out, exact=True)
        if out[2] or out[3]:
            out = env.reset()
            for other in copies:
                assert data_equivalence(other.reset(), out, exact=True)


@pytest.mark.parametrize(
    "kwargs",
    [
        PRIVILEGED,
        {"n_joints": 6, "control": "position", "pixel_noise": 0.5},
        {"n_joints": 3, "features": "image", "camera_jitter_m": 0.01},
    ],
    ids=["privileged", "position", "image"],
)
def test_a_copy_mid_episode_continues_it_bit_for_bit(kwargs) -> None:
    env = gym.make(ENV_ID, **kwargs)
    env.reset(seed=8)
    rng = np.random.default_rng(8)
    for _ in range(5):
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    _continues(env, copies, rng)
    env.close()


def test_a_pickled_env_resets_and_steps_as_the_original() -> None:
    # Gymnasium's own pickle check (tests/envs/test_envs.py), with a seed.
    env = gym.make(ENV_ID, **PRIVILEGED)
    pickled = pickle.loads(pickle.dumps(env))
    assert data_equivalence(env.reset(seed=2), pickled.reset(seed=2), exact=True)
    action = env.action_space.sample()
    assert data_equivalence(env.step(action), pickled.step(action), exact=True)


def test_tuple_options_survive_the_spec_json_round_trip() -> None:
    env = gym.make(ENV_ID, image_size=(320, 240), **PRIVILEGED)
    spec = env.spec
    again = EnvSpec.from_json(spec.to_json())
    assert again == spec
    made = gym.make(again)
    assert made.unwrapped.options.image_size == (320, 240)
    assert made.spec == spec
