"""Fuzz cases of the native vector env (``pkm_gym.benchmarks.checks.fuzz.runner``): its kwargs
(``num_envs``, ``max_episode_steps``, ``autoreset_mode`` beside the single env's
options), its resets (seeds, ``reset_mask``, given tasks, options that are no dict) and
its batched actions, each classed as ``fuzz_classes`` says."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
from hypothesis import strategies as st

from .classes import (
    ACCEPTED,
    ENV_ID,
    CaseTimeout,
    bounded,
    finite_in,
    refusal,
    unclear,
)

ARMS, JOINTS = 3, 3  # the fixed vector env of the reset and action cases
NUMPY_JUNK = [np.True_, np.False_, np.float32(2.1), np.int64(3), np.array(True), np.nan]
COUNT = st.one_of(
    st.integers(1, 5),
    st.sampled_from([0, -1, None, True, 2.0, 2.5, "3", [2], *NUMPY_JUNK]),
)
VECTOR_VALID = {
    "num_envs": st.integers(1, 5),
    "max_episode_steps": st.one_of(st.integers(1, 300), st.none()),
    "autoreset_mode": st.sampled_from(
        ["NextStep", "SameStep", "Disabled", *gym.vector.AutoresetMode]
    ),
    "n_joints": st.sampled_from([2, 3, 6]),
    "pixel_noise": st.floats(0.0, 2.0),
    "reward": st.sampled_from(["dense", "sparse", "log"]),
    "error_obs": st.booleans(),
    "terminate_on_success": st.booleans(),
    "start_within_rad": st.one_of(st.none(), st.floats(0.05, 2.0)),
}
VECTOR_JUNK = {
    "num_envs": COUNT,
    "max_episode_steps": COUNT,
    "autoreset_mode": st.sampled_from([None, "nextstep", 0, 1.5, "", "Same Step"]),
    "features": st.sampled_from(["image", "model"]),
    "control": st.sampled_from(["position", "kinematic"]),
    "camera_error_deg": st.sampled_from([1.0, np.True_]),
    "render_mode": st.sampled_from(["rgb_array", 5, None]),
}


@st.composite
def vector_kwargs(draw) -> dict[str, Any]:
    """Up to five vector-env kwargs, each valid or junk."""
    names = sorted({*VECTOR_VALID, *VECTOR_JUNK})
    kwargs = {}
    for name in draw(st.lists(st.sampled_from(names), max_size=5, unique=True)):
        choices = [VECTOR_VALID.get(name), VECTOR_JUNK.get(name)]
        kwargs[name] = draw(st.one_of(*(one for one in choices if one is not None)))
    return kwargs


def make_vector(**kwargs: Any) -> gym.vector.VectorEnv:
    """The native vector env of ``ENV_ID`` with ``kwargs`` (``num_envs`` among them)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return gym.make_vec(ENV_ID, vectorization_mode="vector_entry_point", **kwargs)


def classify_vector_kwargs(kwargs: dict[str, Any], seed: int) -> str:
    """Make the vector env; if made, reset it and take three random steps."""
    kind = "vector kwargs"
    try:
        with bounded():
            try:
                vec = make_vector(**kwargs)
            except (ValueError, TypeError) as error:
                return refusal(kind, kwargs, error, list(kwargs))
            try:
                vec.action_space.seed(seed)
                obs, _ = vec.reset(seed=seed)
                for _ in range(3):
                    if not finite_in(vec.observation_space, obs):
                        return unclear(kind, kwargs, "observation outside its space")
                    obs, rewards, *_ = vec.step(vec.action_space.sample())
                    if not finite_in(vec.observation_space, obs, rewards):
                        return unclear(kind, kwargs, "observation or reward not finite")
                    if vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.DISABLED:
                        break
            finally:
                vec.close()
    except (Exception, CaseTimeout) as error:
        return unclear(kind, kwargs, error)
    return ACCEPTED


def _seed_values() -> st.SearchStrategy:
    one = st.one_of(st.integers(0, 2**32), st.integers(-5, -1), st.none())
    return st.one_of(
        one,
        st.lists(one, min_size=ARMS, max_size=ARMS),
        st.lists(one, max_size=ARMS + 2),
        st.sampled_from([1.5, "7", True, np.int64(4), np.array([1, 2, 3]), np.nan, (0, 1, 2)]),
    )


SEEDS = _seed_values()
MASKS = st.one_of(
    st.lists(st.booleans(), min_size=ARMS, max_size=ARMS).map(np.array),
    st.just(np.zeros(ARMS, dtype=bool)),
    st.lists(st.booleans(), min_size=0, max_size=ARMS + 2).map(np.array),
    st.lists(st.booleans(), min_size=ARMS, max_size=ARMS),
    st.lists(st.integers(0, 1), min_size=ARMS, max_size=ARMS).map(np.array),
    st.just(np.ones((ARMS, 1), dtype=bool)),
    st.sampled_from([None, 1, "all", True]),
)
ROWS = st.one_of(
    st.lists(st.floats(-0.5, 0.5), min_size=JOINTS, max_size=JOINTS),
    st.lists(
        st.lists(st.floats(-0.5, 0.5), min_size=JOINTS, max_size=JOINTS),
        min_size=ARMS,
        max_size=ARMS,
    ),
    st.lists(st.lists(st.floats(-4, 4), min_size=1, max_size=4), min_size=1, max_size=ARMS + 1),
    st.lists(st.floats(allow_nan=True), min_size=JOINTS, max_size=JOINTS),
    st.sampled_from(["0,0,0", None, 3, {"a": 1}]),
)


@st.composite
def vector_resets(draw) -> tuple[Any, Any]:
    """(seed, options) of one vector reset: options a dict of masks, given tasks and
    sometimes an unknown key, or something that is no dict."""
    seed = draw(SEEDS)
    if draw(st.integers(0, 9)) == 0:
        return seed, draw(st.sampled_from([0, [], 5, "reset_mask", (), 1.5]))
    options: dict[Any, Any] = {}
    if draw(st.booleans()):
        options["reset_mask"] = draw(MASKS)
    for name in ("q_init", "q_goal"):
        if draw(st.integers(0, 3)) == 0:
            options[name] = draw(ROWS)
    if draw(st.integers(0, 19)) == 0:
        options[draw(st.sampled_from(["mask", "q", 0]))] = 1
    return seed, (options or draw(st.sampled_from([None, {}])))


def _names(options: Any) -> list[str]:
    keys = list(map(str, options)) if isinstance(options, dict) else []
    return ["seed", "options", "first reset", *keys]


def classify_vector_reset(vec: gym.vector.VectorEnv, seed: Any, options: Any) -> str:
    """Reset ``vec`` (already reset once, or not: the case says) with ``seed`` and
    ``options``; accepted when its observations stay in the space and a step after it
    does too (or is refused for the arms a mask left finished)."""
    kind, given = "vector reset", {"seed": seed, "options": options}
    try:
        with bounded():
            try:
                obs, info = vec.reset(seed=seed, options=options)
            except (ValueError, TypeError, gym.error.Error) as error:
                return refusal(kind, given, error, _names(options))
            if not finite_in(vec.observation_space, obs):
                return unclear(kind, given, "reset observation outside its space")
            if any(len(value) != vec.num_envs for value in info.values()):
                return unclear(kind, given, "info entries of another length than num_envs")
            obs, rewards, *_ = vec.step(np.zeros((vec.num_envs, JOINTS), dtype=np.float32))
            if not finite_in(vec.observation_space, obs, rewards):
                return unclear(kind, given, "step after the reset not finite or outside its space")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, given, error)
    return ACCEPTED


VECTOR_ACTIONS = st.one_of(
    st.lists(st.floats(-2, 2), min_size=ARMS * JOINTS, max_size=ARMS * JOINTS).map(
        lambda values: np.reshape(values, (ARMS, JOINTS))
    ),
    st.lists(
        st.floats(allow_nan=True, allow_infinity=True),
        min_size=ARMS * JOINTS,
        max_size=ARMS * JOINTS,
    ).map(lambda values: np.reshape(values, (ARMS, JOINTS))),
    st.lists(st.floats(-1, 1), min_size=0, max_size=ARMS * JOINTS + 1).map(np.array),
    st.just(np.zeros((ARMS, JOINTS), dtype=bool)),
    st.just(np.full((ARMS, JOINTS), "0.1")),
    st.just(np.zeros((ARMS, JOINTS), dtype=complex)),
)


def classify_vector_action(vec: gym.vector.VectorEnv, actions: np.ndarray) -> str:
    """Step ``vec`` (reset with a seed) with ``actions``."""
    kind = "vector actions"
    try:
        with bounded():
            vec.reset(seed=0)
            try:
                obs, rewards, *_ = vec.step(actions)
            except ValueError as error:
                return refusal(kind, actions, error, ["actions"])
            if not finite_in(vec.observation_space, obs, rewards):
                return unclear(kind, actions, "observation or reward not finite")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, actions, error)
    return ACCEPTED
