"""Fuzzing the inputs (needs the dev extra's hypothesis): the single env's options,
actions and reset options, the native vector env's kwargs, resets and actions
(``fuzz_vector``), and the files the CLI reads (``fuzz_files``), drawn from valid values
and junk, each case classed as refused clearly (a ValueError or TypeError on one line
that names the input), accepted sanely (finite observations inside the observation
space, finite rewards, a command's expected outcome) or unclear (anything else, a hang
past ``fuzz_classes.CASE_SECONDS`` too: the count that must be 0).
``python -m pkm_gym.benchmarks.checks.fuzz.runner [--cases N] [--file-cases M]`` prints the counts,
the time and the machine; ``tests/test_validation.py`` asserts on the same classes."""

from __future__ import annotations

import argparse
import os
import time
import warnings
from collections import Counter
from typing import Any

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pkm_gym  # noqa: F401  (registers the ids)

from ...harness.harness import machine_description
from . import files as fuzz_files
from . import vector as fuzz_vector
from .classes import (
    ACCEPTED,
    CLASSES,
    ENV_ID,
    UNCLEAR,
    UNCLEAR_CASES,
    CaseTimeout,
    bounded,
    finite_in,
    refusal,
    unclear,
)

NUMPY_JUNK = [np.True_, np.False_, np.float32(2.1), np.int64(3), np.array(True)]
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.sampled_from(["", "0.05", "3", "False", "eye_in_hand", "nan"]),
    st.sampled_from([float("nan"), float("inf"), -float("inf"), -1.0, 0.0, 1e9, 3.0, 2, 6]),
    st.lists(st.integers(-5, 700), max_size=3),
    st.sampled_from(NUMPY_JUNK),
)
VALID = {
    "camera": st.sampled_from(["eye_to_hand", "eye_in_hand"]),
    "n_joints": st.sampled_from([2, 3, 6]),
    "n_markers": st.sampled_from([None, 1, 3, 4]),
    "landmarks": st.sampled_from(["board", "far"]),
    "image_size": st.tuples(st.integers(16, 800), st.integers(16, 600)),
    "max_step": st.floats(0.001, 0.3),
    "success_px": st.floats(0.1, 10.0),
    "pixel_noise": st.floats(0.0, 2.0),
    "camera_jitter_m": st.floats(0.0, 0.02),
    "reward": st.sampled_from(["dense", "sparse"]),
    "terminate_on_success": st.booleans(),
    "margin_px": st.floats(0.0, 80.0),
    "start_within_rad": st.one_of(st.none(), st.floats(0.05, 2.0)),
    "focal_error_pct": st.floats(0.0, 10.0),
    "camera_error_deg": st.floats(0.0, 5.0),
    "render_mode": st.sampled_from([None, "rgb_array"]),
    "max_episode_steps": st.one_of(st.none(), st.integers(1, 300), st.just(-1)),
}
ACTIONS = st.one_of(
    st.lists(st.floats(-2, 2), min_size=3, max_size=3).map(np.array),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4).map(np.array),
    st.lists(st.sampled_from(["0.1", "a"]), min_size=3, max_size=3).map(np.array),
    st.lists(st.booleans(), min_size=3, max_size=3).map(np.array),
    st.lists(st.complex_numbers(max_magnitude=2), min_size=3, max_size=3).map(np.array),
    st.just(np.zeros(3, dtype="datetime64[s]")),
)
JOINTS = st.one_of(
    st.lists(st.floats(-4, 4), min_size=3, max_size=3),
    st.lists(st.floats(-4, 4), min_size=6, max_size=6),
    st.lists(st.floats(allow_nan=True), min_size=3, max_size=3),
    st.lists(st.sampled_from(["1", "x"]), min_size=3, max_size=3),
    st.lists(st.lists(st.floats(-1, 1), max_size=3), min_size=1, max_size=3),  # ragged too
    st.integers(),
)
NOT_DICTS = st.sampled_from([0, [], 5, "q_init", (), 1.5, [("q_init", 0)], {1, 2}])


@st.composite
def env_kwargs(draw) -> dict[str, Any]:
    """Up to four options, each valid or junk, sometimes with a misspelt one."""
    names = draw(st.lists(st.sampled_from(sorted(VALID)), max_size=4, unique=True))
    kwargs = {}
    for name in names:
        kwargs[name] = draw(st.one_of(VALID[name], JUNK) if draw(st.booleans()) else VALID[name])
    if draw(st.integers(0, 9)) == 0:
        kwargs[draw(st.sampled_from(["n_joint", "goal", "cam"]))] = 1
    return kwargs


@st.composite
def reset_options(draw) -> Any:
    """``reset(options=...)``: one or both given configurations, an unknown key, or
    something that is no dict."""
    choice = draw(st.integers(0, 9))
    if choice == 0:
        return draw(NOT_DICTS)
    if choice == 1:
        return {draw(st.sampled_from(["q", "seed", 0])): 1}
    names = ["q_init", "q_goal"] if choice <= 3 else [draw(st.sampled_from(["q_init", "q_goal"]))]
    return {name: draw(JOINTS) for name in names}


def classify_env_kwargs(kwargs: dict[str, Any], seed: int) -> str:
    """Make the env with ``kwargs``; if made, reset it and take three random steps."""
    kind = "env options"
    try:
        with bounded(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                env = gym.make(ENV_ID, **kwargs)
            except (ValueError, TypeError) as error:
                return refusal(kind, kwargs, error, list(kwargs))
            try:
                env.action_space.seed(seed)
                obs, _ = env.reset(seed=seed)
                for _ in range(3):
                    if not finite_in(env.observation_space, obs):
                        return unclear(kind, kwargs, "observation outside its space")
                    obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
                    if not finite_in(env.observation_space, obs, reward):
                        return unclear(kind, kwargs, "observation or reward not finite")
                    if terminated or truncated:
                        break
            finally:
                env.close()
    except (Exception, CaseTimeout) as error:
        return unclear(kind, kwargs, error)
    return ACCEPTED


def classify_action(env: gym.Env, action: np.ndarray) -> str:
    """Step a freshly reset 3-joint env with ``action``."""
    kind = "actions"
    try:
        with bounded():
            env.reset(seed=0)
            try:
                obs, reward, *_ = env.step(action)
            except ValueError as error:
                return refusal(kind, action, error, ["action"])
            if not finite_in(env.observation_space, obs, reward):
                return unclear(kind, action, "observation or reward not finite")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, action, error)
    return ACCEPTED


def classify_reset(env: gym.Env, options: Any) -> str:
    """Reset with ``options``; a refused reset must leave ``step()`` refused."""
    kind = "reset options"
    names = ["options", *map(str, options)] if isinstance(options, dict) else ["options"]
    try:
        with bounded():
            env.reset(seed=0)
            try:
                obs, _ = env.reset(options=options)
            except (ValueError, TypeError) as error:
                try:
                    env.unwrapped.step(np.zeros(env.action_space.shape))
                except RuntimeError:
                    return refusal(kind, options, error, names)
                return unclear(kind, options, "step() ran after a refused reset")
            if not finite_in(env.observation_space, obs):
                return unclear(kind, options, "observation outside its space")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, options, error)
    return ACCEPTED


def _settings(cases: int) -> settings:
    return settings(
        max_examples=cases, deadline=None, database=None, suppress_health_check=list(HealthCheck)
    )


def run_env_fuzz(cases: int) -> dict[str, Counter]:
    """``cases`` draws of each kind of env input, single and vector; the counts by class."""
    counts: dict[str, Counter] = {}
    config = _settings(cases)
    env = gym.make(ENV_ID, n_joints=3, start_within_rad=0.5)
    vec = fuzz_vector.make_vector(num_envs=fuzz_vector.ARMS, n_joints=fuzz_vector.JOINTS)
    vec.reset(seed=0)

    def counted(kind: str, verdict: str) -> None:
        counts.setdefault(kind, Counter())[verdict] += 1

    @config
    @given(kwargs=env_kwargs(), seed=st.integers(0, 2**31 - 1))
    def options(kwargs, seed):
        counted("env options", classify_env_kwargs(kwargs, seed))

    @config
    @given(action=ACTIONS)
    def actions(action):
        counted("actions", classify_action(env, action))

    @config
    @given(options=reset_options())
    def resets(options):
        counted("reset options", classify_reset(env, options))

    @config
    @given(kwargs=fuzz_vector.vector_kwargs(), seed=st.integers(0, 2**31 - 1))
    def vector_options(kwargs, seed):
        counted("vector kwargs", fuzz_vector.classify_vector_kwargs(kwargs, seed))

    @config
    @given(drawn=fuzz_vector.vector_resets())
    def vector_resets(drawn):
        counted("vector resets", fuzz_vector.classify_vector_reset(vec, *drawn))

    @config
    @given(actions=fuzz_vector.VECTOR_ACTIONS)
    def vector_actions(actions):
        counted("vector actions", fuzz_vector.classify_vector_action(vec, actions))

    for run in (options, actions, resets, vector_options, vector_resets, vector_actions):
        run()
    return counts


def run_file_fuzz(cases: int) -> dict[str, Counter]:
    """``cases`` draws of each kind of CLI file (``fuzz_files.FILE_KINDS``)."""
    counts: dict[str, Counter] = {}
    for kind, (strategy, classify) in fuzz_files.FILE_KINDS.items():
        counts[kind] = Counter()
        _file_run(strategy, classify, counts[kind], cases)()
    return counts


def _file_run(strategy: st.SearchStrategy, classify: Any, counter: Counter, cases: int) -> Any:
    """The hypothesis run of one kind of CLI file, counting into ``counter``."""

    @_settings(cases)
    @given(drawn=strategy)
    def run(drawn):
        counter[classify(drawn)] += 1

    return run


def _print(counts: dict[str, Counter], seconds: float) -> None:
    for kind, counter in counts.items():
        shown = ", ".join(f"{label} {counter[label]}" for label in CLASSES)
        print(f"{kind}: {sum(counter.values())} cases: {shown}")
    total = sum(sum(counter.values()) for counter in counts.values())
    unclear_count = sum(counter[UNCLEAR] for counter in counts.values())
    print(f"  {total} cases, {unclear_count} unclear, {seconds:.0f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000, help="draws per env input kind")
    parser.add_argument(
        "--file-cases", type=int, default=100, help="draws per CLI file kind (0: none)"
    )
    args = parser.parse_args()
    print(f"{machine_description()}; load average {os.getloadavg()[0]:.1f} at the start")
    for label, run, cases in (
        ("env inputs", run_env_fuzz, args.cases),
        ("CLI files", run_file_fuzz, args.file_cases),
    ):
        if cases > 0:
            start = time.perf_counter()
            print(f"{label}:")
            _print(run(cases), time.perf_counter() - start)
    for kind, given_text, happened in UNCLEAR_CASES[:30]:
        print(f"unclear {kind}: {given_text} -> {happened}")


if __name__ == "__main__":
    main()
