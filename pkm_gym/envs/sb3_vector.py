"""The native vector env as a stable-baselines3 ``VecEnv`` (SB3 does not consume
Gymnasium vector envs): same-step autoreset with ``terminal_observation`` in each
arm's info, ``TimeLimit.truncated``, and ``compute_reward`` through ``env_method`` for
``HerReplayBuffer``. Needs the ``rl`` extra."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn

from pkm_gym.envs.vector_env import PKMVectorEnv


def make_sb3_vector_env(env_id: str, num_envs: int, **kwargs: Any) -> SB3VectorEnv:
    """``num_envs`` batched arms of ``env_id`` (with its single-env kwargs) for SB3."""
    import gymnasium as gym

    vector = gym.make_vec(
        env_id,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        **kwargs,
    )
    return SB3VectorEnv(vector.unwrapped)


class SB3VectorEnv(VecEnv):
    """A ``PKMVectorEnv`` in same-step autoreset mode, seen through SB3's ``VecEnv``."""

    def __init__(self, vector: PKMVectorEnv) -> None:
        if vector.metadata["autoreset_mode"] != AutoresetMode.SAME_STEP:
            raise ValueError(
                'SB3 resets on the same step: make the vector env with autoreset_mode="SameStep"'
            )
        self.vector = vector
        self._actions: np.ndarray | None = None
        super().__init__(
            vector.num_envs, vector.single_observation_space, vector.single_action_space
        )

    def reset(self) -> dict[str, np.ndarray]:
        """New tasks for every arm, seeded by ``seed()`` when it was called."""
        seed = self._seeds[0]
        obs, _ = self.vector.reset(seed=seed)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, terminated, truncated, info = self.vector.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [
            {"is_success": bool(success), "rms_px": float(rms)}
            for success, rms in zip(info["is_success"], info["rms_px"], strict=True)
        ]
        if "final_obs" in info:  # the finished arms' info: that of their last step
            final = info["final_info"]
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = info["final_obs"][i]
                infos[i]["is_success"] = bool(final["is_success"][i])
                infos[i]["rms_px"] = float(final["rms_px"][i])
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.vector.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.vector, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.vector, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        """Only ``compute_reward`` (batched, HER): one result per index asked for."""
        if method_name != "compute_reward":
            raise AttributeError(f"the batched arms have no per-arm method {method_name!r}")
        result = self.vector.compute_reward(*args, **kwargs)
        return [result] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices=None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
