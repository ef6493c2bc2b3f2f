"""RL Baselines3 Zoo (the zoo extra) on pkm-gym: every env id has an entry of
``pkm_gym/rl_zoo/*.yml`` for each algorithm, the zoo's own parser and the algorithm accept
it, it equals the trainer's table in ``controllers/learning/rl_hyperparams.toml``, and the zoo's
``train`` and ``enjoy`` entry points run it. The zoo runs in processes of its own: importing
``rl_zoo3`` replaces Gymnasium's TimeLimit for every env made after it."""

from __future__ import annotations

import csv
import importlib.util
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

if importlib.util.find_spec("rl_zoo3") is None:
    pytest.skip("the zoo extra is not installed: pip install -e '.[zoo]'", allow_module_level=True)

import torch  # noqa: E402
from stable_baselines3 import SAC, HerReplayBuffer  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

import pkm_gym  # noqa: E402, F401  (registers the ids)
from pkm_gym import rl_zoo  # noqa: E402
from pkm_gym.controllers.learning.training import hyperparameters  # noqa: E402

ENV_IDS = sorted(key for key in gym.registry if key.startswith("pkm_gym/"))
#: Keys of a zoo entry that are not keyword arguments of the algorithm: those that
#: rl_zoo3.exp_manager.ExperimentManager._preprocess_hyperparams takes out (2.9.2).
ZOO_ONLY = {"n_timesteps", "n_envs", "monitor_kwargs"}
HER_KEYS = {"observation", "achieved_goal", "desired_goal"}
#: Run in a process of its own: each entry through the zoo's parser, then the algorithm
#: built with what the parser gives it (a small replay buffer: the entries' is 1M
#: transitions); prints what the zoo kept and the model got, as JSON.
PROBE = """
import argparse, copy, inspect, json, sys, tempfile
import gymnasium as gym
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.utils import ALGOS
from stable_baselines3.common.vec_env import DummyVecEnv
from pkm_gym import rl_zoo

found = []
for algo in rl_zoo.ALGOS:
    for env_id, entry in rl_zoo.load(algo).items():
        manager = ExperimentManager(argparse.Namespace(), algo, env_id, tempfile.mkdtemp())
        kwargs, *_ = manager._preprocess_hyperparams(copy.deepcopy(entry))
        small = {"buffer_size": 1000} if "buffer_size" in kwargs else {}
        env = gym.make(env_id)
        model = ALGOS[algo](env=DummyVecEnv([lambda: env]), **{**kwargs, **small})
        found.append({
            "algo": algo, "env_id": env_id, "policy": kwargs["policy"],
            "unknown": sorted(set(kwargs) - set(inspect.signature(ALGOS[algo]).parameters)),
            "normalize": manager.normalize, "n_timesteps": manager.n_timesteps,
            "info_keywords": list(manager.monitor_kwargs.get("info_keywords", ())),
            "buffer": type(getattr(model, "replay_buffer", None)).__name__,
            "gamma": model.gamma, "net_arch": model.policy.net_arch,
        })
print(json.dumps(found))
"""


def _zoo_env() -> dict[str, str]:
    """This process's environment, with the HuggingFace hub offline."""
    return {**os.environ, "HF_HUB_OFFLINE": "1"}


@pytest.fixture(scope="module")
def parsed() -> dict[tuple[str, str], dict[str, Any]]:
    """What ``PROBE`` found, by (algo, env id)."""
    result = subprocess.run(
        [sys.executable, "-c", PROBE],
        env=_zoo_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    found = json.loads(result.stdout.splitlines()[-1])
    return {(row["algo"], row["env_id"]): row for row in found}


@pytest.mark.parametrize("algo", rl_zoo.ALGOS)
def test_every_registered_id_has_an_entry(algo: str) -> None:
    entries = rl_zoo.load(algo)
    missing, unknown = set(ENV_IDS) - set(entries), set(entries) - set(ENV_IDS)
    assert not missing, f"add entries to {rl_zoo.config_file(algo)} for {sorted(missing)}"
    assert not unknown, f"{rl_zoo.config_file(algo)} has entries for unknown ids {sorted(unknown)}"


@pytest.mark.slow
@pytest.mark.parametrize("algo", rl_zoo.ALGOS)
def test_every_entry_is_taken_by_the_zoo_and_the_algorithm(algo: str, parsed) -> None:
    assert "rl_zoo3" not in sys.modules  # the zoo ran in the probe's process only
    for env_id, entry in rl_zoo.load(algo).items():
        row = parsed[algo, env_id]
        assert row["unknown"] == [], env_id
        assert row["policy"] == "MultiInputPolicy"  # the Dict observation
        assert row["normalize"] is True
        assert row["n_timesteps"] == entry["n_timesteps"] > 0
        assert row["gamma"] == entry["gamma"]
        assert row["net_arch"] == entry["policy_kwargs"]["net_arch"]
        env = gym.make(env_id)
        _, info = env.reset(seed=0)
        assert set(row["info_keywords"]) <= set(info)
        if entry.get("replay_buffer_class") == "HerReplayBuffer":
            assert row["buffer"] == "HerReplayBuffer"
            # What SB3's HerReplayBuffer needs of the env.
            assert set(env.observation_space.spaces) == HER_KEYS
            assert callable(getattr(env.unwrapped, "compute_reward", None))
        env.close()


def _normalisation(value: Any) -> dict[str, Any] | None:
    """VecNormalize's keyword arguments that differ from its defaults (None: no
    VecNormalize), from a zoo ``normalize`` (bool or dict) or a trainer table."""
    if value in (None, False):
        return None
    if value is True:
        return {}
    defaults = {
        name: parameter.default
        for name, parameter in inspect.signature(VecNormalize).parameters.items()
    }
    return {key: given for key, given in value.items() if defaults.get(key) != given}


@pytest.mark.parametrize("algo", rl_zoo.ALGOS)
def test_entries_equal_the_trainer_table(algo: str) -> None:
    table = hyperparameters(algo)
    expected_norm = _normalisation(table.pop("normalize", None))
    for env_id, entry in rl_zoo.load(algo).items():
        zoo = {key: value for key, value in entry.items() if key not in ZOO_ONLY}
        assert _normalisation(zoo.pop("normalize", None)) == expected_norm, env_id
        assert zoo == table, env_id


def _monitor_rows(path: Path) -> tuple[dict[str, Any], list[tuple[float, int]]]:
    """A Monitor file's header (JSON) and its (return, length) rows."""
    header, *lines = path.read_text().splitlines()
    rows = [(float(row["r"]), int(row["l"])) for row in csv.DictReader(lines)]
    return json.loads(header.lstrip("#")), rows


def _eval_env(stats: Path, env_id: str) -> VecNormalize:
    """One env of ``env_id`` with observations normalised by the saved statistics, frozen,
    rewards as the env gives them: what the zoo's enjoy makes."""
    venv = VecNormalize.load(str(stats), DummyVecEnv([lambda: Monitor(gym.make(env_id))]))
    venv.training, venv.norm_reward = False, False
    return venv


def _rollout(model: Any, venv: VecNormalize, seed: int, steps: int) -> list[tuple[float, int]]:
    """Episodes (return, length) of ``model`` acting deterministically for ``steps`` steps
    on ``venv`` seeded with ``seed``."""
    venv.seed(seed)
    obs, episodes = venv.reset(), []
    for _ in range(steps):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, _, infos = venv.step(action)
        if "episode" in infos[0]:
            episodes.append((float(infos[0]["episode"]["r"]), int(infos[0]["episode"]["l"])))
    return episodes


def _zoo(entry_point: str, *args: str, cwd: Path) -> None:
    command = [sys.executable, "-m", f"rl_zoo3.{entry_point}", *args]
    result = subprocess.run(
        command, cwd=cwd, env=_zoo_env(), capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-4000:]


@pytest.mark.slow
def test_zoo_trains_and_enjoy_runs_the_model(tmp_path: Path) -> None:
    env_id, steps, starts, eval_steps = "pkm_gym/Puma560EyeToHand-v0", 300, 200, 450
    common = ["--algo", "sac", "--env", env_id, "--gym-packages", "pkm_gym", "-f", "logs"]
    common += ["--device", "cpu", "--num-threads", "1"]
    # HER samples only from finished episodes (200 steps), hence learning_starts 200; a
    # small buffer for the short run.
    overrides = ["-params", f"learning_starts:{starts}", "buffer_size:2000"]
    train = ["--conf-file", "pkm_gym.rl_zoo.sac", "-n", str(steps), "--seed", "0"]
    _zoo("train", *common, *train, "--eval-freq", "-1", *overrides, cwd=tmp_path)
    run = tmp_path / "logs" / "sac" / "pkm_gym-Puma560EyeToHand-v0_1"
    model_file = run / "pkm_gym-Puma560EyeToHand-v0.zip"
    stats = run / "pkm_gym-Puma560EyeToHand-v0" / "vecnormalize.pkl"
    assert model_file.is_file() and stats.is_file()

    entry = rl_zoo.load("sac")[env_id]
    venv = _eval_env(stats, env_id)
    model = SAC.load(model_file, env=venv, device="cpu")  # HER's buffer needs the env
    assert model.num_timesteps == steps
    assert model._n_updates == steps - starts  # one gradient step per env step after the start
    assert model.gamma == entry["gamma"] and model.batch_size == entry["batch_size"]
    assert model.lr_schedule(1.0) == entry["learning_rate"]
    assert model.policy.net_arch == entry["policy_kwargs"]["net_arch"]
    assert model.replay_buffer_class is HerReplayBuffer
    assert model.replay_buffer_kwargs["n_sampled_goal"] == 4
    assert model.buffer_size == 2000  # the -params override
    assert model.observation_space == gym.make(env_id).observation_space

    enjoy = ["--no-render", "-n", str(eval_steps), "--seed", "7", "--reward-log", "eval"]
    _zoo("enjoy", *common, *enjoy, cwd=tmp_path)
    header, episodes = _monitor_rows(tmp_path / "eval" / "0.monitor.csv")
    assert header["env_id"] == env_id
    assert episodes and sum(length for _, length in episodes) <= eval_steps
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as --num-threads 1: the same float32 kernels
    try:
        expected = _rollout(model, venv, seed=7, steps=eval_steps)
    finally:
        torch.set_num_threads(threads)
    assert [length for _, length in episodes] == [length for _, length in expected]
    np.testing.assert_allclose(
        [ret for ret, _ in episodes], [ret for ret, _ in expected], rtol=1e-5
    )
