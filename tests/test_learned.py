"""Training SB3 agents on a pkm-gym env writes a model and its records; ``sb3:FOLDER``
loads it back, without unpickling, as a controller that acts within the action space and
as SB3's own zip does, and refuses a missing file or a model trained for another env."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.policies import ActorCriticPolicy  # noqa: E402
from stable_baselines3.sac.policies import SACPolicy  # noqa: E402

from pkm_gym import controllers  # noqa: E402
from pkm_gym.controllers.learned import SB3Policy  # noqa: E402
from pkm_gym.controllers.learning.training import CURVE_COLUMNS, hyperparameters, train  # noqa: E402
from pkm_gym.controllers.models.policy_files import (  # noqa: E402
    DESCRIPTION_FILE,
    NORMALIZER_FILE,
    WEIGHTS_FILE,
    ObservationNormalizer,
    file_sha256,
)

SAFE_FILES = (DESCRIPTION_FILE, WEIGHTS_FILE, NORMALIZER_FILE)
ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
# Short episodes, so a few hundred steps finish several.
ENV_KWARGS = {"n_joints": 3, "max_episode_steps": 50}
STEPS = 300
# Test-only: learning starts early and PPO rolls out 128 steps at a time.
OVERRIDES = {"sac": {"learning_starts": 100}, "ppo": {"n_steps": 128}}


@pytest.fixture(scope="module", params=["sac", "ppo"])
def trained(request, tmp_path_factory):
    algo = request.param
    out_dir = tmp_path_factory.mktemp(algo)
    result = train(
        algo, ENV_ID, ENV_KWARGS, STEPS, out_dir, seed=1, progress=False, overrides=OVERRIDES[algo]
    )
    return algo, result


def test_training_writes_model_and_records(trained) -> None:
    algo, result = trained
    safe_files = [
        result.folder / name for name in (DESCRIPTION_FILE, WEIGHTS_FILE, NORMALIZER_FILE)
    ]
    for path in (result.model, result.learning_curve_csv, result.learning_curve_png, *safe_files):
        assert path.is_file() and path.stat().st_size > 0
    assert json.loads(safe_files[0].read_text())["algo"] == algo
    assert result.vecnormalize is not None and result.vecnormalize.is_file()
    assert result.model.name == "model.zip"
    assert result.vecnormalize.name == "model_vecnormalize.pkl"
    assert result.learning_curve_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in result.model.parent.iterdir() if "partial" in p.name]

    with result.learning_curve_csv.open() as file:
        rows = list(csv.DictReader(file))
    assert tuple(rows[0]) == CURVE_COLUMNS
    assert len(rows) == result.episodes >= STEPS // ENV_KWARGS["max_episode_steps"]
    lengths = [int(row["episode_length"]) for row in rows]
    assert all(1 <= length <= ENV_KWARGS["max_episode_steps"] for length in lengths)
    # One env: an episode ends at the step count of all the episodes so far.
    assert [int(row["timesteps"]) for row in rows] == list(np.cumsum(lengths))
    assert all(float(row["episode_reward"]) < 0 for row in rows)  # minus a pixel error
    assert {row["is_success"] for row in rows} <= {"0", "1"}

    record = json.loads(result.metadata.read_text())
    expected_steps = STEPS if algo == "sac" else 3 * OVERRIDES["ppo"]["n_steps"]
    assert record["steps_requested"] == STEPS
    assert record["steps_done"] == result.steps_done == expected_steps
    assert record["algo"] == algo and record["env_id"] == ENV_ID
    assert record["env_kwargs"] == ENV_KWARGS and record["seed"] == 1
    assert record["stopped_by_wall_clock"] is False
    assert record["hyperparameters"] == {**hyperparameters(algo), **OVERRIDES[algo]}
    assert record["machine"]["torch_threads"] == 1
    assert set(record["versions"]) >= {"stable_baselines3", "torch", "gymnasium", "mujoco"}


def test_loaded_policy_acts_within_the_action_space(trained) -> None:
    algo, result = trained
    env = gym.make(ENV_ID, n_joints=3)
    controller = controllers.make("sb3:" + str(result.folder), env)
    assert isinstance(controller, SB3Policy)
    assert isinstance(controller.policy, {"sac": SACPolicy, "ppo": ActorCriticPolicy}[algo])
    assert isinstance(controller.normalizer, ObservationNormalizer)
    obs, info = env.reset(seed=0)
    controller.reset(obs, info)
    actions = []
    for _ in range(5):
        action = controller.act(obs, info)
        assert env.action_space.contains(action)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        assert not truncated
        if terminated:
            break
    # Deterministic: the same observation gives the same action.
    np.testing.assert_array_equal(controller.act(obs, info), controller.act(obs, info))
    assert controller.diagnostics["phase"] == "policy"
    assert controller.diagnostics["jacobian"] is None
    env.close()


def test_safe_files_act_as_the_trusted_zip(trained) -> None:
    _, result = trained
    env = gym.make(ENV_ID, n_joints=3)
    safe = controllers.make("sb3:" + str(result.folder), env)
    trusted = controllers.make("sb3:" + str(result.model), env, trust=True)
    assert not isinstance(trusted.normalizer, ObservationNormalizer)  # SB3's VecNormalize
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        np.testing.assert_array_equal(safe.act(obs, info), trusted.act(obs, info))
    env.close()


def test_the_safe_files_record_the_sha256_of_the_weights_and_statistics(trained) -> None:
    _, result = trained
    description = json.loads((result.folder / DESCRIPTION_FILE).read_text())
    assert description["sha256"] == {
        name: file_sha256(result.folder / name) for name in (WEIGHTS_FILE, NORMALIZER_FILE)
    }


def test_model_for_another_env_is_refused(trained) -> None:
    _, result = trained
    env = gym.make(ENV_ID, n_joints=6)
    with pytest.raises(ValueError, match="trained with n_joints=3; this env has n_joints=6"):
        controllers.make("sb3:" + str(result.folder), env)
    with pytest.raises(ValueError, match="n_joints=3"):  # SB3's zip is checked alike
        controllers.make("sb3:" + str(result.model), env, trust=True)
    env.close()


def test_missing_or_unreadable_model_is_refused(tmp_path) -> None:
    env = gym.make(ENV_ID, n_joints=3)
    with pytest.raises(ValueError, match="no model at"):
        SB3Policy(env, str(tmp_path / "absent.zip"))
    with pytest.raises(ValueError, match="no model at"):
        controllers.make("sb3:" + str(tmp_path), env)  # a folder with no model
    broken = tmp_path / "broken.zip"
    broken.write_bytes(b"not a zip archive")
    with pytest.raises(ValueError, match="cannot read"):
        controllers.make("sb3:" + str(broken), env, trust=True)
    (tmp_path / "training.json").write_text(
        json.dumps({"env_id": ENV_ID, "env_kwargs": ENV_KWARGS})
    )
    (tmp_path / DESCRIPTION_FILE).write_text('{"algo": "dqn", "policy": "MlpPolicy"}')
    with pytest.raises(ValueError, match="algo 'dqn'"):
        controllers.make("sb3:" + str(tmp_path), env)
    env.close()


def test_wall_clock_limit_stops_training_early(tmp_path) -> None:
    result = train("ppo", ENV_ID, ENV_KWARGS, 10_000, tmp_path, max_wall_s=0.0, progress=False)
    record = json.loads(result.metadata.read_text())
    assert record["stopped_by_wall_clock"] is True
    assert result.steps_done < 10_000
    assert result.model.is_file()


def test_unknown_algo_is_refused(tmp_path) -> None:
    with pytest.raises(ValueError, match="unknown algo"):
        train("dqn", ENV_ID, ENV_KWARGS, 10, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_the_learning_curve_names_what_each_reward_kind_sums() -> None:
    """Every reward kind the env offers has its own return label on the curve's plot."""
    from typing import get_args, get_type_hints

    from pkm_gym.controllers.learning.sb3_outputs import RETURN_LABELS
    from pkm_gym.envs.options import EnvOptions

    kinds = get_args(get_type_hints(EnvOptions)["reward"])
    assert set(RETURN_LABELS) == set(kinds)
    assert len(set(RETURN_LABELS.values())) == len(kinds)
