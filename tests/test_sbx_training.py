"""``pkm-gym train --algo sbx-*`` (the sbx extra): a short sbx SAC run on four arms of the
native vector env records one update per env step after learning starts, a learning
curve of every finished episode, and a policy that ``sb3:DIR`` runs as sbx's own JAX
actor does; the actor export (CrossQ's batch renormalisation folded) against sbx."""

from __future__ import annotations

import csv
import json
import pickle

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("sbx")

from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

from pkm_gym import controllers  # noqa: E402
from pkm_gym.cli import main  # noqa: E402
from pkm_gym.controllers.learning.sbx_training import (  # noqa: E402
    SBX_ALGORITHMS,
    export_policy,
    sbx_class,
    sbx_hyperparameters,
)
from pkm_gym.controllers.learning.training import CURVE_COLUMNS  # noqa: E402
from pkm_gym.controllers.models.policy_files import load_policy  # noqa: E402

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
ENV_KWARGS = {"n_joints": 3, "max_episode_steps": 50}
ARMS, STEPS = 4, 1200  # learning starts at the table's 1,000 env steps


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("sbx") / "run"
    argv = ["train", "--algo", "sbx-sac", "--env", ENV_ID, "--env-kwargs", json.dumps(ENV_KWARGS)]
    argv += ["--steps", str(STEPS), "--num-envs", str(ARMS), "--seed", "3", "--out", str(out)]
    assert main([*argv, "--quiet"]) == 0
    return out


@pytest.mark.slow
def test_the_record_states_the_budget_and_update_to_data_ratio(trained) -> None:
    record = json.loads((trained / "training.json").read_text())
    table = sbx_hyperparameters("sbx-sac")
    assert record["algo"] == "sbx-sac" and record["hyperparameters"] == table
    assert record["num_envs"] == ARMS and record["seed"] == 3
    assert record["steps_done"] == STEPS
    assert record["learning_starts"] == table["learning_starts"] == 1000
    # gradient_steps = -1: one gradient step per env step once learning has started.
    assert record["update_to_data"] == 1.0
    assert record["gradient_steps_done"] == STEPS - record["learning_starts"]
    assert {"sbx", "jax"} <= set(record["versions"])


@pytest.mark.slow
def test_the_learning_curve_has_a_row_per_finished_episode(trained) -> None:
    with (trained / "learning_curve.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert tuple(rows[0]) == CURVE_COLUMNS
    # Episodes may end at success before the time limit; each arm's finished episodes
    # last its STEPS / ARMS steps but for the one still running.
    lengths = [int(row["episode_length"]) for row in rows]
    assert all(1 <= length <= ENV_KWARGS["max_episode_steps"] for length in lengths)
    assert STEPS - ARMS * ENV_KWARGS["max_episode_steps"] < sum(lengths) <= STEPS
    steps = [int(row["timesteps"]) for row in rows]
    assert steps == sorted(steps) and all(s % ARMS == 0 and 0 < s <= STEPS for s in steps)
    assert len(rows) == json.loads((trained / "training.json").read_text())["episodes"]


@pytest.mark.slow
def test_the_safe_policy_acts_as_sbx_does(trained) -> None:
    """``sb3:DIR`` (torch, the exported actor) against sbx's own model.zip (JAX) on the
    same observations, normalised by the run's VecNormalize."""
    env = gym.make(ENV_ID, **ENV_KWARGS)
    safe = controllers.make(f"sb3:{trained}", env)
    own = sbx_class("sbx-sac").load(
        trained / "model.zip", env=DummyVecEnv([lambda: gym.make(ENV_ID, **ENV_KWARGS)])
    )
    normalizer = pickle.loads((trained / "model_vecnormalize.pkl").read_bytes())
    for seed in range(5):
        obs, info = env.reset(seed=seed)
        action = safe.act(obs, info)
        assert env.action_space.contains(action)
        batch = normalizer.normalize_obs({key: value[None] for key, value in obs.items()})
        expected, _ = own.predict(batch, deterministic=True)
        np.testing.assert_allclose(action, expected[0], atol=1e-5)
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("algo", sorted(SBX_ALGORITHMS))
def test_the_exported_actor_is_the_sbx_actor(algo, tmp_path) -> None:
    """Untrained models, CrossQ's running statistics and renormalisation set at random
    so that folding them is tested; random observations of the env's space."""
    import jax.numpy as jnp

    venv = VecNormalize(DummyVecEnv([lambda: gym.make(ENV_ID, **ENV_KWARGS)]))
    model = sbx_class(algo)("MultiInputPolicy", venv, seed=0, policy_kwargs={"net_arch": [16, 8]})
    rng = np.random.default_rng(0)
    state = model.policy.actor_state
    if hasattr(state, "batch_stats"):

        def jitter(layer: dict, names: tuple[str, ...], low: float, high: float) -> dict:
            drawn = {n: jnp.asarray(rng.uniform(low, high, layer[n].shape)) for n in names}
            return {**layer, **drawn}

        stats = {k: jitter(v, ("mean", "var"), 0.2, 2.0) for k, v in state.batch_stats.items()}
        params = {
            k: jitter(v, ("scale", "bias"), 0.5, 1.5) if k.startswith("BatchRenorm") else v
            for k, v in state.params.items()
        }
        model.policy.actor_state = state.replace(batch_stats=stats, params=params)
    export_policy(model, None, tmp_path)
    env = gym.make(ENV_ID, **ENV_KWARGS)
    safe = load_policy(tmp_path, env)
    env.observation_space.seed(0)
    for _ in range(5):
        obs = env.observation_space.sample()
        expected, _ = model.predict({k: v[None] for k, v in obs.items()}, deterministic=True)
        got, _ = safe.predict({k: v[None] for k, v in obs.items()}, deterministic=True)
        np.testing.assert_allclose(got, expected, atol=1e-5)
    venv.close()
    env.close()
