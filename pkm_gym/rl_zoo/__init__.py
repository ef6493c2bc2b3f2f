"""RL Baselines3 Zoo (``rl_zoo3``) hyperparameters for every pkm-gym env id: one YAML file
per algorithm beside this module (``sac.yml``, ``ppo.yml``) in the zoo's own format, the
tables of ``controllers/learning/rl_hyperparams.toml`` that ``pkm-gym train`` uses. The zoo reads
them by module (``--conf-file pkm_gym.rl_zoo.sac``) or by path (``config_file("sac")``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

#: The algorithms with a file here, by the zoo's names for them.
ALGOS = ("sac", "ppo")


def config_file(algo: str) -> Path:
    """The zoo YAML file of ``algo`` (one of ``ALGOS``)."""
    if algo not in ALGOS:
        raise ValueError(f"no RL Zoo hyperparameters for {algo!r}; valid: {list(ALGOS)}")
    return Path(__file__).with_name(f"{algo}.yml")


def load(algo: str) -> dict[str, dict[str, Any]]:
    """The entries of ``algo``'s file, env id to hyperparameters, each its own dict (the
    zoo edits the entry it reads)."""
    with config_file(algo).open() as file:
        entries = yaml.safe_load(file)
    # yaml shares one dict among an anchor's aliases; a copy per id.
    return {env_id: yaml.safe_load(yaml.safe_dump(entry)) for env_id, entry in entries.items()}
