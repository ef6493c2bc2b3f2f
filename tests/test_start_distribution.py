"""Where a task's start is drawn: within 1 rad per joint of the goal by default (the
benchmark's local tasks), over the whole joint ranges with ``start_within_rad=None``
(Python) or ``inf`` (TOML), and over the whole ranges for the report's 2-DOF ids."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from pkm_gym.benchmarks.harness.suites import get_suite
from pkm_gym.envs.options import START_WITHIN_RAD, EnvOptions

PUMA = "pkm_gym/Puma560EyeToHand-v0"
SEEDS = range(12)


def _start_offsets(env_id: str, **kwargs) -> np.ndarray:
    """|start - goal| per joint (rad), one row per seed."""
    with gym.make(env_id, privileged_info=True, **kwargs) as env:
        rows = []
        for seed in SEEDS:
            _, info = env.reset(seed=seed)
            rows.append(np.abs(info["privileged_q"] - info["privileged_q_goal"]))
    return np.array(rows)


def test_the_default_start_is_within_one_rad_of_the_goal() -> None:
    assert START_WITHIN_RAD == 1.0
    assert EnvOptions.from_kwargs().start_within_rad == 1.0
    offsets = _start_offsets(PUMA, n_joints=6)
    assert offsets.max() <= 1.0 + 1e-12


@pytest.mark.parametrize("whole", [None, math.inf])
def test_none_or_inf_draws_over_the_whole_joint_ranges(whole) -> None:
    assert EnvOptions.from_kwargs(start_within_rad=whole).start_within_rad is None
    offsets = _start_offsets(PUMA, n_joints=6, start_within_rad=whole)
    assert offsets.max() > 1.5  # beyond what the default allows, on some joint


@pytest.mark.parametrize("env_id", ["pkm_gym/Puma560TwoDof-v0", "pkm_gym/Puma560FarLandmark-v0"])
def test_the_report_examples_keep_the_whole_ranges(env_id: str) -> None:
    with gym.make(env_id) as env:
        assert env.unwrapped.options.start_within_rad is None
    if env_id.endswith("TwoDof-v0"):  # the far landmark's own visibility keeps it closer
        assert _start_offsets(env_id).max() > 1.5


@pytest.mark.parametrize("bad", [-1.0, 0.0, math.nan, -math.inf, "inf"])
def test_other_values_are_refused_by_name(bad) -> None:
    with pytest.raises(ValueError, match="start_within_rad"):
        EnvOptions.from_kwargs(start_within_rad=bad)


def test_a_toml_suite_says_whole_ranges_with_inf(tmp_path) -> None:
    path = tmp_path / "full.toml"
    path.write_text(
        'controllers = ["pkm"]\n[[suite]]\nname = "full"\nenv = "pkm_gym/Puma560EyeToHand-v0"\n'
        'env_kwargs = { n_joints = 3, start_within_rad = inf }\nseeds = "0"\n'
    )
    (suite,) = get_suite(str(path))
    assert suite.env_kwargs["start_within_rad"] == math.inf
    env = suite.make_env()
    try:
        assert env.unwrapped.options.start_within_rad is None
    finally:
        env.close()
