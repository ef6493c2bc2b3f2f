"""Without the rl extra: suites skip their learned policies with one line, a named
policy and ``train`` fail with one line that says what to install."""

from __future__ import annotations

import gymnasium as gym
import pytest

import pkm_gym  # noqa: F401
from pkm_gym import cli, controllers, extras
from pkm_gym.cli import bench


@pytest.fixture
def no_rl(monkeypatch):
    monkeypatch.setattr(extras, "has_extra", lambda name: name != "rl")


def test_a_named_policy_says_which_extra_to_install(no_rl) -> None:
    env = gym.make("pkm_gym/Puma560EyeToHand-v0", n_joints=3)
    with pytest.raises(extras.MissingExtraError, match=r'pip install "pkm-gym\[rl\]"'):
        controllers.make("sb3:puma560_eye_to_hand_3j_sac", env)


def test_bench_skips_a_suites_own_policies_with_one_line(no_rl, monkeypatch, capsys) -> None:
    from pkm_gym.benchmarks.harness.suites import get_suite

    monkeypatch.setattr("pkm_gym.extras.has_extra", lambda name: name != "rl")
    (smoke,) = get_suite("smoke")
    assert any(spec.startswith("sb3:") for spec in smoke.extra_controllers)
    (kept,) = bench._without_missing_policies([smoke])
    assert not any(spec.startswith("sb3:") for spec in kept.specs)
    assert kept.controllers == smoke.controllers
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rl extra" in err[0]


def test_a_missing_module_of_an_extra_is_named_with_its_install_line() -> None:
    error = cli._named_extra(ModuleNotFoundError("No module named 'ray'", name="ray"))
    assert isinstance(error, extras.MissingExtraError)
    assert 'pip install "pkm-gym[ray]"' in str(error)
    other = ModuleNotFoundError("No module named 'nope'", name="nope")
    assert cli._named_extra(other) is other
