"""DAgger and BC from the pkm controller (controllers.imitation): who acts, what is
labelled, and that the student saves in the safe format and loads as ``sb3:FOLDER``."""

from __future__ import annotations

import json
from dataclasses import replace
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
    collect,
    collecting_kwargs,
    fit,
    fresh_losses,
    imitate,
    student_actions,
    vector_env,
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
    vector = vector_env(ENV_ID, {**KWARGS, "terminate_on_success": False}, 4, 30)
    obs, labels, errors, steps = collect(
        vector, _experts(4), None, 1.0, np.random.default_rng(0), 3
    )
    assert steps == 4 * 30 and errors.shape == (len(labels),)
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
    vector = vector_env(ENV_ID, kwargs, 4, 30)
    obs, labels, errors, steps = collect(vector, experts, None, 1.0, np.random.default_rng(0), 3)
    # The exact Gauss-Newton step never explores: every step is a labelled servo step.
    assert len(labels) == steps == 4 * 30
    # It drove each arm to its goal: the error (obs, asinh of px; the arms' states
    # interleave step by step) fell from start to end.
    error_px = np.abs(np.sinh(obs["error"])).max(axis=1).reshape(30, 4)
    assert np.all(error_px[-1] < 0.1 * error_px[0])
    # The recorded RMS errors are those of the observed errors (RMS over the points of
    # the per-point distance).
    per_point = np.sinh(obs["error"]).reshape(len(labels), -1, 2)
    rms = np.sqrt(np.mean(np.sum(per_point**2, axis=2), axis=1))
    np.testing.assert_allclose(errors, rms, rtol=1e-3, atol=1e-3)
    without = vector_env(ENV_ID, {**KWARGS, "terminate_on_success": False}, 1, 5)
    with pytest.raises(ValueError, match="privileged_info=True"):
        collect(without, _experts(1, "ibvs-exact"), None, 1.0, np.random.default_rng(0), 3)


def test_at_beta_zero_the_student_acts_and_the_expert_watches() -> None:
    vector = vector_env(ENV_ID, {**KWARGS, "terminate_on_success": False}, 1, 25)
    student = _still_student(vector)
    obs, labels, _, _ = collect(vector, _experts(1), student, 0.0, np.random.default_rng(0), 3)
    # The still student holds the arm in servo steps (only the expert's exploring and
    # boost moves move it), while the expert keeps asking for a move to the goal.
    assert _repeats(obs["observation"]) > 0.5
    assert np.median(np.abs(labels).max(axis=1)) > 0.1
    obs, _, _, _ = collect(vector, _experts(1), student, 1.0, np.random.default_rng(0), 3)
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
    vector = vector_env(ENV_ID, KWARGS, 2, 10)
    batch, _ = vector.reset(seed=0)
    assert batch["error"].shape == (2, 8) and vector.single_observation_space["error"].shape == (8,)
    assert "error" not in gym.make(ENV_ID, n_joints=3).observation_space.spaces


def test_the_refit_grows_with_the_data_and_weighs_the_goal_as_told() -> None:
    config = DaggerConfig(gradient_steps=100, batch_size=10, refit_epochs=2.0, goal_weight=0.25)
    assert config.refit_steps(200) == 100  # 2 passes of 200 states: 40 minibatches
    assert config.refit_steps(1000) == 200
    assert DaggerConfig().refit_steps(10**6) == DaggerConfig().gradient_steps
    errors = np.array([0.5, 1.0, 1.5, np.nan], dtype=np.float32)
    np.testing.assert_array_equal(config.weights(errors), [0.25, 0.25, 1.0, 1.0])
    assert DaggerConfig().weights(errors) is None
    for bad, words in (
        ({"goal_weight": 0.0}, "goal_weight must be > 0"),
        ({"refit_epochs": -1.0}, "refit_epochs must be >= 0"),
        ({"goal_px": float("nan")}, "goal_px must be a finite number"),
        ({"beta_decay": 1.5}, "beta_decay must be at most 1"),
        ({"net_arch": ()}, "at least one layer"),
        ({"gradient_steps": True}, "gradient_steps must be a whole number"),
    ):
        with pytest.raises(ValueError, match=words):
            DaggerConfig(**bad)


def _data(n: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    vector = vector_env(ENV_ID, {**KWARGS, "terminate_on_success": False}, 1, 5)
    space = vector.single_observation_space
    rng = np.random.default_rng(0)
    obs = {key: rng.uniform(-1, 1, (n, *s.shape)).astype(np.float32) for key, s in space.items()}
    return obs, rng.uniform(-0.5, 0.5, (n, 3)).astype(np.float32)


def test_the_weighted_fit_is_the_plain_one_at_unit_weights_and_follows_its_weights() -> None:
    vector = vector_env(ENV_ID, {**KWARGS, "terminate_on_success": False}, 1, 5)
    obs, labels = _data(64)
    config = DaggerConfig(gradient_steps=60, batch_size=16)
    students = []
    for weights in (None, np.ones(64, dtype=np.float32)):
        torch.manual_seed(0)
        student = _still_student(vector)
        fit(student, obs, labels, config, torch.Generator().manual_seed(1), weights)
        students.append(student_actions(student, obs))
    np.testing.assert_allclose(students[0], students[1], atol=1e-5)
    # A weight near zero on the first half: the student fits the second half better
    # than the first, and better than an unweighted student fits it.
    weights = np.where(np.arange(64) < 32, 1e-4, 1.0).astype(np.float32)
    torch.manual_seed(0)
    student = _still_student(vector)
    fit(student, obs, labels, replace(config, gradient_steps=600), torch.Generator(), weights)
    mse = np.mean((student_actions(student, obs) - labels) ** 2, axis=1)
    assert mse[32:].mean() < 0.5 * mse[:32].mean()


def test_fresh_losses_split_at_the_goal() -> None:
    vector = vector_env(ENV_ID, {**KWARGS, "terminate_on_success": False}, 1, 5)
    obs, labels = _data(4)
    student = _still_student(vector)  # acts 0: the loss is the labels' mean square
    errors = np.array([0.5, 3.0, 4.0, 1.0], dtype=np.float32)
    goal, off = fresh_losses(student, obs, labels, errors, goal_px=1.0)
    assert goal == pytest.approx(np.mean(labels[[0, 3]] ** 2), abs=1e-6)
    assert off == pytest.approx(np.mean(labels[[1, 2]] ** 2), abs=1e-6)
    assert fresh_losses(student, obs, labels, errors + 10, goal_px=1.0)[0] is None
