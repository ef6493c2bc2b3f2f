"""Fuzzing the env's inputs (needs the dev extra's hypothesis): env options, actions and
reset options drawn from valid values and junk, each case classed as refused clearly (a
ValueError or TypeError on one line that names the input), accepted sanely (finite
observations inside the observation space, finite rewards) or unclear (anything else:
the count that must be 0). ``python -m pkm_gym.benchmarks.fuzz [--cases N]`` prints the
counts; ``tests/test_validation.py`` asserts on the same classes."""

from __future__ import annotations

import argparse
import warnings
from collections import Counter
from typing import Any

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pkm_gym  # noqa: F401  (registers the ids)

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
REFUSED, ACCEPTED, UNCLEAR = "refused clearly", "accepted sanely", "unclear"
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.sampled_from(["", "0.05", "3", "False", "eye_in_hand", "nan"]),
    st.sampled_from([float("nan"), float("inf"), -float("inf"), -1.0, 0.0, 1e9, 3.0, 2, 6]),
    st.lists(st.integers(-5, 700), max_size=3),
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
}
ACTIONS = st.one_of(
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
    st.integers(),
)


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


def _clear(error: Exception, names: list[str]) -> bool:
    message = str(error)
    return "\n" not in message and any(name in message for name in names)


def _sane(env: gym.Env, obs: dict[str, np.ndarray], reward: float = 0.0) -> bool:
    finite = all(np.all(np.isfinite(value)) for value in obs.values())
    return finite and env.observation_space.contains(obs) and bool(np.isfinite(reward))


def classify_env_kwargs(kwargs: dict[str, Any], seed: int) -> str:
    """Make the env with ``kwargs``; if made, reset it and take three random steps."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            env = gym.make(ENV_ID, **kwargs)
        except (ValueError, TypeError) as error:
            return REFUSED if _clear(error, list(kwargs)) else UNCLEAR
        except Exception:
            return UNCLEAR
    try:
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        for _ in range(3):
            if not _sane(env, obs):
                return UNCLEAR
            obs, reward, terminated, _, _ = env.step(env.action_space.sample())
            if not _sane(env, obs, reward):
                return UNCLEAR
            if terminated:
                break
    except Exception:
        return UNCLEAR
    finally:
        env.close()
    return ACCEPTED


def classify_action(env: gym.Env, action: np.ndarray) -> str:
    """Step a freshly reset 3-joint env with ``action``."""
    env.reset(seed=0)
    try:
        obs, reward, *_ = env.step(action)
    except ValueError as error:
        return REFUSED if _clear(error, ["action"]) else UNCLEAR
    except Exception:
        return UNCLEAR
    return ACCEPTED if _sane(env, obs, reward) else UNCLEAR


def classify_reset_option(env: gym.Env, name: str, q: Any) -> str:
    """Reset with ``{name: q}``; a refused reset must leave ``step()`` refused."""
    env.reset(seed=0)
    try:
        obs, _ = env.reset(options={name: q})
    except ValueError as error:
        try:
            env.unwrapped.step(np.zeros(env.action_space.shape))
        except RuntimeError:
            return REFUSED if _clear(error, [name]) else UNCLEAR
        return UNCLEAR
    except Exception:
        return UNCLEAR
    return ACCEPTED if _sane(env, obs) else UNCLEAR


def run_fuzz(cases: int) -> dict[str, Counter]:
    """``cases`` draws of each input kind; the counts by class."""
    counts = {"env options": Counter(), "actions": Counter(), "reset options": Counter()}
    config = settings(
        max_examples=cases, deadline=None, database=None, suppress_health_check=list(HealthCheck)
    )
    env = gym.make(ENV_ID, n_joints=3, start_within_rad=0.5)

    @config
    @given(kwargs=env_kwargs(), seed=st.integers(0, 2**31 - 1))
    def options(kwargs, seed):
        counts["env options"][classify_env_kwargs(kwargs, seed)] += 1

    @config
    @given(action=ACTIONS)
    def actions(action):
        counts["actions"][classify_action(env, action)] += 1

    @config
    @given(name=st.sampled_from(["q_init", "q_goal"]), q=JOINTS)
    def resets(name, q):
        counts["reset options"][classify_reset_option(env, name, q)] += 1

    for run in (options, actions, resets):
        run()
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000, help="draws per input kind")
    for kind, counter in run_fuzz(parser.parse_args().cases).items():
        total = sum(counter.values())
        shown = ", ".join(f"{label} {counter[label]}" for label in (REFUSED, ACCEPTED, UNCLEAR))
        print(f"{kind}: {total} cases: {shown}")


if __name__ == "__main__":
    main()
