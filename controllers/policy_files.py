"""The safe files of a trained stable-baselines3 policy, read without unpickling anything:
``policy.json`` (algorithm, policy class by name, its keyword arguments), the policy's
weights as ``policy.safetensors`` and, when observations were normalised,
``vecnormalize.json`` (VecNormalize's observation statistics)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from safetensors.torch import load_file, save
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import VecNormalize

from pkm_gym.atomic_files import write_bytes_atomic, write_text_atomic
from pkm_gym.nesting import loads_json

DESCRIPTION_FILE = "policy.json"
WEIGHTS_FILE = "policy.safetensors"
NORMALIZER_FILE = "vecnormalize.json"
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"sac": SAC, "ppo": PPO, "td3": TD3}
#: The largest networks a policy.json may describe, checked before any is built: units
#: of one layer, layers of one network, critics (SAC, TD3) and parameters in all (every
#: network, target networks included; 10,000,000 float32 are 40 MB). The shipped models
#: hold at most 256 units a layer, 2 layers and 90,000 parameters.
MAX_LAYER_WIDTH = 4096
MAX_LAYERS = 16
MAX_CRITICS = 10
MAX_PARAMETERS = 10_000_000


@dataclass(frozen=True)
class ObservationNormalizer:
    """VecNormalize's observation scaling from its saved statistics, per Dict key."""

    means: dict[str, np.ndarray]
    variances: dict[str, np.ndarray]
    clip_obs: float
    epsilon: float

    def normalize_obs(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``obs`` with each saved key scaled as ``VecNormalize.normalize_obs`` does."""
        normalized = dict(obs)
        for key, mean in self.means.items():
            scaled = (obs[key] - mean) / np.sqrt(self.variances[key] + self.epsilon)
            normalized[key] = np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)
        return normalized


def _algorithm_name(model: BaseAlgorithm) -> str:
    for name, algorithm in ALGORITHMS.items():
        if isinstance(model, algorithm):
            return name
    raise ValueError(f"cannot save a {type(model).__name__}; supported: {sorted(ALGORITHMS)}")


def _policy_alias(model: BaseAlgorithm) -> str:
    for alias, policy_class in model.policy_aliases.items():
        if type(model.policy) is policy_class:
            return alias
    raise ValueError(f"{type(model.policy).__name__} is not a policy that SB3 names")


def _normalizer_record(normalizer: VecNormalize) -> dict[str, Any]:
    if not isinstance(normalizer.obs_rms, dict):
        raise ValueError("only the statistics of Dict observations are saved")
    return {
        "clip_obs": float(normalizer.clip_obs),
        "epsilon": float(normalizer.epsilon),
        "obs_rms": {
            key: {
                "mean": normalizer.obs_rms[key].mean.tolist(),
                "var": normalizer.obs_rms[key].var.tolist(),
            }
            for key in normalizer.norm_obs_keys
        },
    }


def save_policy(model: BaseAlgorithm, normalizer: VecNormalize | None, folder: Path) -> None:
    """Write ``model``'s policy (and ``normalizer``'s observation statistics when it
    normalises observations) into ``folder`` as the safe files."""
    description = {
        "algo": _algorithm_name(model),
        "policy": _policy_alias(model),
        "policy_kwargs": model.policy_kwargs,
    }
    try:
        description_text = json.dumps(description, indent=2) + "\n"
    except TypeError as error:
        raise ValueError(f"policy_kwargs must be plain JSON values: {error}") from error
    # Copies: safetensors refuses tensors that share memory (a shared features extractor).
    weights = {key: value.detach().clone() for key, value in model.policy.state_dict().items()}
    write_bytes_atomic(folder / WEIGHTS_FILE, save(weights))
    write_text_atomic(folder / DESCRIPTION_FILE, description_text)
    if normalizer is not None and normalizer.norm_obs:
        record = _normalizer_record(normalizer)
        write_text_atomic(folder / NORMALIZER_FILE, json.dumps(record, indent=2) + "\n")


def _read_json(path: Path) -> Any:
    try:
        return loads_json(path.read_text(), str(path))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"cannot read {path}: {error}") from error


def _constant_rate(_progress: float) -> float:
    return 0.0  # the optimiser that SB3 policies build is never stepped here


@contextmanager
def _cannot_load(folder: Path) -> Iterator[None]:
    """Any error of the block (bad kwargs, a missing or bad file, misfitting weights) as
    one ValueError naming ``folder``."""
    try:
        yield
    except Exception as error:
        raise ValueError(f"cannot load the policy in {folder}: {error}") from error


def _check_sizes(kwargs: dict[str, Any], path: Path) -> None:
    """ValueError naming the limit that ``kwargs``' ``net_arch`` (a list of widths, or a
    dict of them per network) or ``n_critics`` exceeds; read before anything is built."""
    arch = kwargs.get("net_arch", [])
    for net in arch.values() if isinstance(arch, dict) else [arch]:
        if not isinstance(net, list):
            continue
        if len(net) > MAX_LAYERS:
            raise ValueError(
                f"{path}: net_arch has a network of {len(net)} layers, over MAX_LAYERS "
                f"({MAX_LAYERS})"
            )
        for width in net:
            if isinstance(width, int) and width > MAX_LAYER_WIDTH:
                raise ValueError(
                    f"{path}: net_arch has a layer of {width} units, over MAX_LAYER_WIDTH "
                    f"({MAX_LAYER_WIDTH})"
                )
    critics = kwargs.get("n_critics", 2)
    if isinstance(critics, int) and critics > MAX_CRITICS:
        raise ValueError(f"{path}: n_critics={critics} is over MAX_CRITICS ({MAX_CRITICS})")


def _parameter_count(policy_class: type[BasePolicy], env: gym.Env, kwargs: dict[str, Any]) -> int:
    """The numbers in the state dict that ``policy_class(**kwargs)`` builds for ``env``
    (every network, target networks included), counted on torch's meta device, which
    allocates no memory for them."""

    class OnMeta(policy_class):  # SB3 moves each sub-network to the policy's device
        @property
        def device(self) -> torch.device:
            return torch.device("meta")

    with torch.device("meta"):
        policy = OnMeta(env.observation_space, env.action_space, _constant_rate, **kwargs)
    return sum(tensor.numel() for tensor in policy.state_dict().values())


def load_policy(folder: Path, env: gym.Env) -> BasePolicy:
    """The policy saved in ``folder``, built for ``env``'s spaces on the CPU; ValueError
    when a file is missing or malformed or the weights do not fit those spaces."""
    path = folder / DESCRIPTION_FILE
    description = _read_json(path)
    if not isinstance(description, dict):
        raise ValueError(f"{path} is not a JSON object")
    algo, alias = description.get("algo"), description.get("policy")
    if algo not in ALGORITHMS:
        raise ValueError(f"{path}: algo {algo!r} is not one of {sorted(ALGORITHMS)}")
    aliases = ALGORITHMS[algo].policy_aliases
    if alias not in aliases:
        raise ValueError(f"{path}: policy {alias!r} is not one of {sorted(aliases)}")
    kwargs = description.get("policy_kwargs", {})
    if not isinstance(kwargs, dict):
        raise ValueError(f"{path}: policy_kwargs must be a JSON object")
    _check_sizes(kwargs, path)
    policy_class = aliases[alias]
    with _cannot_load(folder):
        count = _parameter_count(policy_class, env, kwargs)
    if count > MAX_PARAMETERS:
        raise ValueError(
            f"{path}: the policy would hold {count} parameters, over MAX_PARAMETERS "
            f"({MAX_PARAMETERS})"
        )
    with _cannot_load(folder):
        policy = policy_class(env.observation_space, env.action_space, _constant_rate, **kwargs)
        policy.load_state_dict(load_file(folder / WEIGHTS_FILE, device="cpu"), strict=True)
    policy.set_training_mode(False)
    return policy


def load_normalizer(folder: Path, env: gym.Env) -> ObservationNormalizer | None:
    """The observation statistics saved in ``folder``, or None when it has none;
    ValueError when they are malformed or do not fit ``env``'s observation space."""
    path = folder / NORMALIZER_FILE
    if not path.is_file():
        return None
    record = _read_json(path)
    try:
        statistics = record["obs_rms"]
        means = {key: np.asarray(rms["mean"], dtype=float) for key, rms in statistics.items()}
        variances = {key: np.asarray(rms["var"], dtype=float) for key, rms in statistics.items()}
        normalizer = ObservationNormalizer(
            means, variances, float(record["clip_obs"]), float(record["epsilon"])
        )
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise ValueError(f"{path} does not hold VecNormalize statistics: {error!r}") from error
    space = env.observation_space
    for key, mean in means.items():
        known = isinstance(space, spaces.Dict) and key in space.spaces
        wanted = space[key].shape if known else None
        if wanted is None or mean.shape != wanted or variances[key].shape != wanted:
            raise ValueError(f"{path}: statistics of {key!r} do not fit the observation {space}")
    return normalizer
