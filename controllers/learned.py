"""A trained stable-baselines3 policy (SAC, PPO or TD3) as a controller: its action is the
policy's output in [-1, 1] for the env's Dict observation, computed on the CPU.

A model folder in the safe format (``policy_files``) loads without unpickling anything.
SB3's own ``.zip`` and ``_vecnormalize.pkl`` files are unpickled when loaded, which runs
whatever code they hold, so they load only with ``trust=True``. Either way the model's
``training.json``, where there is one, must name the env it runs on, with the same options
but for those of the task (``FREE_OPTIONS``)."""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy

from pkm_gym.envs.observation_codec import observation_from
from pkm_gym.envs.spaces import ERROR_BOUND, error_observation
from pkm_gym.measurement import Measurement

from .base import Controller
from .models.policy_files import (
    DESCRIPTION_FILE,
    ObservationNormalizer,
    load_normalizer,
    load_policy,
)
from .models.shipped_models import resolve_model
from .models.training_env import TRAINING_FILE, check_training_env

#: SB3's model file in a folder that ``pkm-gym train --out`` wrote.
ZIP_FILE = "model.zip"
#: Statistics of a VecNormalize wrapper saved beside ``model.zip``: ``model_vecnormalize.pkl``.
VECNORMALIZE_SUFFIX = "_vecnormalize.pkl"
#: Each algorithm by the base class of the policies it saves.
ALGORITHM_OF_POLICY: tuple[tuple[type[BasePolicy], type[BaseAlgorithm]], ...] = (
    (SACPolicy, SAC),
    (TD3Policy, TD3),
    (ActorCriticPolicy, PPO),
)
TRUST_HINT = "load it only from a source you trust, with --trust-model (python: trust=True)"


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
    space differs from ``env``'s. Off-policy models load without their replay buffer.
    This unpickles the file: call it only for a file from a trusted source."""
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
    none; ValueError when the file holds something else. This unpickles the file: call
    it only for a file from a trusted source."""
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


Normalizer = ObservationNormalizer | VecNormalize


def open_model(path: Path, env: gym.Env, trust: bool) -> tuple[BasePolicy, Normalizer | None]:
    """The policy and observation normaliser saved at ``path`` for ``env``: a folder in the
    safe format, or SB3's ``.zip`` (or a folder holding ``model.zip``) only when ``trust``."""
    if path.is_dir() and (path / DESCRIPTION_FILE).is_file():
        check_training_env(path / TRAINING_FILE, env)
        spaces_of = _with_error_space(env) if _trained_with_error(path) else env
        return load_policy(path, spaces_of, trust), load_normalizer(path, spaces_of, trust)
    zip_path = path / ZIP_FILE if path.is_dir() else path
    if not zip_path.is_file():
        raise ValueError(
            f"no model at {path}: give a folder that pkm-gym train --out wrote, "
            "or a stable-baselines3 .zip"
        )
    if not trust:
        raise ValueError(
            f"{zip_path} is a stable-baselines3 pickle file, and loading one runs any code "
            f"it holds: {TRUST_HINT}"
        )
    record = zip_path.parent / TRAINING_FILE
    if record.is_file():
        check_training_env(record, env)
    return load_model(zip_path, env).policy, load_vecnormalize(zip_path)


def _trained_with_error(folder: Path) -> bool:
    """Whether the model in ``folder`` saw ``obs["error"]`` (its ``training.json``)."""
    record = json.loads((folder / TRAINING_FILE).read_text())
    return bool(record.get("env_kwargs", {}).get("error_obs", False))


def _with_error_space(env: gym.Env) -> gym.Env | SimpleNamespace:
    """``env``, or its spaces with ``error`` added when its observation lacks it."""
    if "error" in env.observation_space.spaces:
        return env
    achieved = env.observation_space["achieved_goal"]
    error = spaces.Box(-ERROR_BOUND, ERROR_BOUND, achieved.shape, np.float32)
    observation = spaces.Dict({**env.observation_space.spaces, "error": error})
    return SimpleNamespace(observation_space=observation, action_space=env.action_space)


class SB3Policy(Controller):
    """A trained stable-baselines3 policy: ``path`` names a shipped model or is a path
    (``shipped_models.resolve_model``). Observations are normalised with the saved
    VecNormalize statistics when the model has them (rewards are not used). ``trust``
    allows SB3's pickle files, which can run code: only for a trusted source. It is
    built from the env it runs on (its training record must name that env) and acts on
    measurements as every controller does, through the observation that env would give
    (``envs.observation_codec``)."""

    name = "sb3"
    phase = "policy"

    def __init__(
        self, env: gym.Env, path: str, deterministic: bool = True, trust: bool = False
    ) -> None:
        if not isinstance(env, gym.Env):
            raise ValueError("a learned policy is built from the env it was trained for")
        super().__init__(env)
        self.path = resolve_model(path)
        self.policy, self.normalizer = open_model(self.path, env, trust)
        self.deterministic = bool(deterministic)
        derive = "error" in self.policy.observation_space.spaces
        self._error_scale = env.unwrapped.reward_fn.scale if derive else None

    def _reset(self, m: Measurement) -> None:
        pass  # the policy has no memory between steps

    def _act(self, m: Measurement) -> np.ndarray:
        return self.act_batch(observation_from(self.spec, m))

    def act_batch(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Actions in [-1, 1] for one observation, or (N, n) for a batch of N (the
        policy has no memory, so arms of a vector env share it)."""
        if self._error_scale is not None and "error" not in obs:
            error = error_observation(obs["achieved_goal"], obs["desired_goal"], self._error_scale)
            obs = {**obs, "error": error}
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        return self.policy.predict(obs, deterministic=self.deterministic)[0]
