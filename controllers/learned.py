"""A saved stable-baselines3 policy (SAC, PPO or TD3) as a controller: its action is the
policy's output in [-1, 1] for the env's Dict observation, loaded on the CPU."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pkm_gym.controllers.base import Controller
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy

#: Statistics of a VecNormalize wrapper saved beside ``model.zip``: ``model_vecnormalize.pkl``.
VECNORMALIZE_SUFFIX = "_vecnormalize.pkl"
#: Each algorithm by the base class of the policies it saves.
ALGORITHM_OF_POLICY: tuple[tuple[type[BasePolicy], type[BaseAlgorithm]], ...] = (
    (SACPolicy, SAC),
    (TD3Policy, TD3),
    (ActorCriticPolicy, PPO),
)


def _algorithm(policy_class: Any, path: Path) -> type[BaseAlgorithm]:
    for base, algorithm in ALGORITHM_OF_POLICY:
        if isinstance(policy_class, type) and issubclass(policy_class, base):
            return algorithm
    names = ", ".join(algorithm.__name__ for _, algorithm in ALGORITHM_OF_POLICY)
    raise ValueError(f"{path} holds a {policy_class!r} policy; supported algorithms: {names}")


def _check_spaces(data: dict[str, Any], env: gym.Env, path: Path) -> None:
    for name in ("observation_space", "action_space"):
        saved, wanted = data.get(name), getattr(env, name)
        if saved != wanted:
            raise ValueError(
                f"the model at {path} was trained for {name} {saved}, the env has {wanted}"
            )


def load_model(path: str | Path, env: gym.Env) -> BaseAlgorithm:
    """The SB3 model saved at ``path`` (``.zip``) on the CPU, its algorithm read from the
    file; ValueError when the file is missing or unreadable or its observation or action
    space differs from ``env``'s. Off-policy models load without their replay buffer."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no stable-baselines3 model file at {path}")
    try:
        data, _, _ = load_from_zip_file(path, device="cpu")
    except Exception as error:  # a bad zip, JSON or pickle raises any of several types
        raise ValueError(f"cannot read a stable-baselines3 model from {path}: {error}") from error
    if not data or "policy_class" not in data:
        raise ValueError(f"{path} is not a stable-baselines3 model (no policy class)")
    algorithm = _algorithm(data["policy_class"], path)
    _check_spaces(data, env, path)
    custom_objects: dict[str, Any] = {}
    if "replay_buffer_class" in data:
        # A one-transition buffer: hindsight replay would otherwise need the training env.
        dict_obs = isinstance(data["observation_space"], spaces.Dict)
        custom_objects = {
            "replay_buffer_class": DictReplayBuffer if dict_obs else ReplayBuffer,
            "replay_buffer_kwargs": {},
            "buffer_size": 1,
        }
    return algorithm.load(path, device="cpu", custom_objects=custom_objects)


def load_vecnormalize(model_path: str | Path) -> VecNormalize | None:
    """The VecNormalize statistics saved beside ``model_path``, or None when there are
    none; ValueError when the file holds something else."""
    model_path = Path(model_path)
    path = model_path.with_name(model_path.stem + VECNORMALIZE_SUFFIX)
    if not path.is_file():
        return None
    try:
        with path.open("rb") as file:
            statistics = pickle.load(file)
    except Exception as error:  # unpickling raises any of several types
        raise ValueError(f"cannot read VecNormalize statistics from {path}: {error}") from error
    if not isinstance(statistics, VecNormalize):
        raise ValueError(f"{path} holds a {type(statistics).__name__}, not VecNormalize")
    return statistics


class SB3Policy(Controller):
    """A trained stable-baselines3 policy. Observations are normalised with the saved
    VecNormalize statistics when the model has them (rewards are not used). Loading
    unpickles parts of the files: load only models from a trusted source."""

    name = "sb3"
    phase = "policy"

    def __init__(self, env: gym.Env, path: str, deterministic: bool = True) -> None:
        super().__init__(env)
        self.path = Path(path)
        self.model = load_model(self.path, env)
        self.normalizer = load_vecnormalize(self.path)
        self.deterministic = bool(deterministic)

    def _reset(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        pass  # the policy has no memory between steps

    def _act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        return self.model.predict(obs, deterministic=self.deterministic)[0]
