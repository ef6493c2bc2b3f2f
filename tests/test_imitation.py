"""DAgger and BC from the pkm controller (controllers.imitation): who acts, what is
labelled, and that the student saves in the safe format and loads as ``sb3:FOLDER``."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.policies import (  # noqa: E402
    ActorCriticPolicy,
    MultiInputActorCriticPolicy,
)

from pkm_gym import controllers  # noqa: E402
from pkm_gym.controllers.learning.imitation import (  # noqa: E402
    CURVE_COLUMNS,
    DaggerConfig,
    _vector,
    collect,
    collecting_kwargs,
    imitate,
)

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
KWARGS = {"n_joints": 3, "start_within_rad": 1.0, "error_obs": True}


def _experts(arms: int, name: str = "pkm") -> list[controllers.Controller]:
    single = gym.make(ENV_ID, **KWARGS)
    return [controllers.make(name, single) for _ in range(arms)]


def _still_student(vector: gym.vector.VectorEnv) -> ActorCriticPolicy:
    """A student whose deterministic action is always zero."""
    policy = MultiInputActorCriticPolicy(
        vector.single_observation_space, vector.single_action_space, lambda _: 0.0
    )
    with torch.no_grad():
        policy.action_net.weight.zero_()
        policy.action_net.bias.zero_()
    return policy


def test_the_expert_acts_at_beta_one_and_only_servo_steps_are_labelled() -> None:
    vector = _vector(ENV_ID, {**KWARGS, "terminate_on_success": False}, 4, 30)
    obs, labels, steps = collect(vector, _experts(4), None, 1.0, np.random.default_rng(0), 3)
    assert steps == 4 * 30
    # 3 joints: the first steps explore (unlabelled), so fewer labels than steps.
    assert 0 < len(labels) < steps
    assert obs["error"].shape == (len(labels), 8)
    assert np.all(np.abs(labels) <= 1.0 + 1e-6)
    # The expert drove: its last labels are the near-zero steps of holding the goal.
    assert np.all(np.abs(labels[-4:]) < 0.1)


def _repeats(states: np.ndarray) -> float:
    """Fraction of consecutive labelled states that are exactly the one before."""
    return float(np.mean(np.all(states[1:] == states[:-1], axis=1)))


def test_the_oracle_expert_collects_with_privileged_info_and_labels_every_step() -> None:
    experts = _experts(4, "ibvs-exact")
    kwargs = collecting_kwargs(KWARGS, experts[0])
    assert kwargs == {**KWARGS, "terminate_on_success": False, "privileged_info": True}
    assert collecting_kwargs(KWARGS, _experts(1)[0]) == {**KWARGS, "terminate_on_success": False}
    vector = _vector(ENV_ID, kwargs, 4, 30)
    obs, labels, steps = collect(vector, experts, None, 1.0, np.random.default_rng(0), 3)
    # The exact Gauss-Newton step never explores: every step is a labelled servo step.
    assert len(labels) == steps == 4 * 30
    # It drove each arm to its goal: the error (obs, asinh of px; the arms' states
    # interleave step by step) fell from start to end.
    error_px = np.abs(np.sinh(obs["error"])).max(axis=1).reshape(30, 4)
    assert np.all(error_px[-1] < 0.1 * error_px[0])
    without = _vector(ENV_ID, {**KWARGS, "terminate_on_success": False}, 1, 5)
    with pytest.raises(ValueError, match="privileged_info=True"):
        collect(without, _experts(1, "ibvs-exact"), None, 1.0, np.random.default_rng(0), 3)


def test_at_beta_zero_the_student_acts_and_the_expert_watches() -> None:
    vector = _vector(ENV_ID, {**KWARGS, "terminate_on_success": False}, 1, 25)
    student = _still_student(vector)
    obs, labels, _ = collect(vector, _experts(1), student, 0.0, np.random.default_rng(0), 3)
    # The still student holds the arm in servo steps (only the expert's exploring and
    # boost moves move it), while the expert keeps asking for a move to the goal.
    assert _repeats(obs["observation"]) > 0.5
    assert np.median(np.abs(labels).max(axis=1)) > 0.1
    obs, _, _ = collect(vector, _experts(1), student, 1.0, np.random.default_rng(0), 3)
    assert _repeats(obs["observation"]) < 0.2  # beta 1: the expert moves it every step


def test_imitate_writes_a_student_that_loads_as_sb3(tmp_path: Path) -> None:
    config = DaggerConfig(iterations=2, arms=8, horizon=30, gradient_steps=20)
    record = imitate(ENV_ID, KWARGS, tmp_path, config, seed=1, command="test")
    assert record["algo"] == "dagger" and record["env_steps"] > 0
    assert json.loads((tmp_path / "training.json").read_text())["command"] == "test"
    header = (tmp_path / "learning_curve.csv").read_text().splitlines()[0]
    assert tuple(header.split(",")) == CURVE_COLUMNS
    # It runs on the env without error_obs too: the error is derived from the goals.
    for kwargs in (KWARGS, {"n_joints": 3, "start_within_rad": 1.0}):
        env = gym.make(ENV_ID, **kwargs)
        policy = controllers.make(f"sb3:{tmp_path}", env)
        obs, info = env.reset(seed=4)
        policy.reset(obs, info)
        action = policy.act(obs, info)
        assert action.shape == (3,) and np.all(np.abs(action) <= 1.0)


def test_the_learners_env_options_log_reward_and_error_observation() -> None:
    env = gym.make(ENV_ID, **KWARGS, reward="log")
    obs, info = env.reset(seed=2)
    error_px = (info["goal_px"] - info["features_px"]).ravel()
    np.testing.assert_allclose(np.sinh(obs["error"]), error_px, rtol=1e-4, atol=1e-3)
    obs, reward, *_, info = env.step(np.zeros(3))
    assert reward == pytest.approx(-np.log1p(info["rms_px"]) / np.log(101.0), rel=1e-5)
    vector = _vector(ENV_ID, KWARGS, 2, 10)
    batch, _ = vector.reset(seed=0)
    assert batch["error"].shape == (2, 8) and vector.single_observation_space["error"].shape == (8,)
    assert "error" not in gym.make(ENV_ID, n_joints=3).observation_space.spaces
