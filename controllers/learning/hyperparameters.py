"""The hyperparameters of the SB3 and sbx trainers (``training``): the tables of
``rl_hyperparams.toml`` beside this module, overrides checked against a table and the
algorithm's constructor and merged into it, and an update-to-data ratio as gradient
steps."""

from __future__ import annotations

import copy
import inspect
import sys
from pathlib import Path
from typing import Any

from stable_baselines3 import PPO, SAC, HerReplayBuffer
from stable_baselines3.common.base_class import BaseAlgorithm

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

HYPERPARAMS_FILE = Path(__file__).with_name("rl_hyperparams.toml")
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"sac": SAC, "ppo": PPO}
REPLAY_BUFFERS = {"HerReplayBuffer": HerReplayBuffer}
#: The JAX algorithms of the sbx extra (``sbx_training``), trained by ``training.train``:
#: ``--algo`` name -> the sbx class's name.
SBX_ALGORITHMS = {"sbx-sac": "SAC", "sbx-tqc": "TQC", "sbx-crossq": "CrossQ"}


def hyperparameters(algo: str) -> dict[str, Any]:
    """The hyperparameter table of ``algo`` (``"sac"``, ``"ppo"`` or one of
    ``SBX_ALGORITHMS``) from the TOML file."""
    valid = sorted(ALGORITHMS) + list(SBX_ALGORITHMS)
    if algo not in valid:
        raise ValueError(f"unknown algo {algo!r}; valid: {valid}")
    with HYPERPARAMS_FILE.open("rb") as file:
        tables = tomllib.load(file)
    return copy.deepcopy(tables[algo])


def utd_overrides(
    algo: str, ratio: float, num_envs: int, overrides: dict[str, Any]
) -> dict[str, Any]:
    """The ``gradient_steps`` that give ``ratio`` gradient steps per env step on
    ``num_envs`` arms (``train_freq`` steps of them between updates, from ``overrides``
    or the table); ValueError for PPO, or where that count is not whole."""
    if algo != "sac" and algo not in SBX_ALGORITHMS:
        raise ValueError(f"an update-to-data ratio is for sac and sbx-*, not {algo!r}")
    train_freq = overrides.get("train_freq", hyperparameters(algo).get("train_freq", 1))
    if not isinstance(train_freq, int):
        raise ValueError("an update-to-data ratio needs an integer train_freq (env steps)")
    steps = ratio * train_freq * num_envs
    if steps < 1 or abs(steps - round(steps)) > 1e-9:
        raise ValueError(
            f"an update-to-data ratio of {ratio:g} on {num_envs} arm(s) with train_freq "
            f"{train_freq} is {steps:g} gradient steps per update: it must be a whole number"
        )
    return {"gradient_steps": int(round(steps))}


def check_overrides(algo: str, overrides: dict[str, Any]) -> None:
    """ValueError naming an override that is neither a hyperparameter of the table nor an
    argument of the algorithm's constructor."""
    table = hyperparameters(algo)
    if algo in SBX_ALGORITHMS:
        from .sbx_training import sbx_class

        cls: type = sbx_class(algo)
    else:
        cls = ALGORITHMS[algo]
    known = set(table) | set(inspect.signature(cls.__init__).parameters) - {"self", "env"}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(
            f"unknown hyperparameter {unknown[0]!r} for {algo}; valid: {sorted(known)}"
        )


def merged(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` updated with ``overrides``; nested tables are updated key by key."""
    combined = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(combined.get(key), dict):
            combined[key] = {**combined[key], **value}
        else:
            combined[key] = value
    return combined


def run_hyperparameters(run: dict[str, Any]) -> dict[str, Any]:
    """The hyperparameters the run's model is built with: the table (and overrides) of
    ``run``, for an sbx algorithm with ``learning_starts`` raised where hindsight replay
    needs it (``sbx_training.effective_hyperparameters``; sbx's install checked first)."""
    hp = run["hyperparameters"]
    if run["algo"] not in SBX_ALGORITHMS:
        return hp
    from .sbx_training import effective_hyperparameters, sbx_class

    sbx_class(run["algo"])  # the install check, before an env is built
    return effective_hyperparameters(hp, run["env_id"], run["env_kwargs"], run["num_envs"])
