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

from pkm_gym.envs.generators import generator_from_state, generator_state
from pkm_gym.envs.vector.vector_env import FAILURES, PKMVectorEnv

#: The vector env's arrays that ``SB3VectorEnv.state`` keeps: joint angles (rad, all
#: joints), goal pixels (px) and their normalised form, the latest measurement (px,
#: visibility), steps of each arm's episode and which arms reset at the next step.
STATE_ARRAYS = (
    "q",
    "q_goal",
    "q_start",
    "goal_px",
    "_desired",
    "features_px",
    "_visible",
    "steps",
    "_autoreset",
)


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
            {"is_success": bool(success), "rms_px": float(rms), "failure": failure}
            for success, rms, failure in zip(
                info["is_success"], info["rms_px"], info["failure"], strict=True
            )
        ]
        if "final_obs" in info:  # the finished arms' info: that of their last step
            final = info["final_info"]
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = info["final_obs"][i]
                infos[i]["is_success"] = bool(final["is_success"][i])
                infos[i]["rms_px"] = float(final["rms_px"][i])
                # HER's compute_reward reads it (PKMVectorEnv.compute_reward).
                infos[i]["failure"] = final["failure"][i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.vector.close()

    def state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The arms' state between two steps, as JSON values (the generators') and
        arrays (``STATE_ARRAYS``, failure codes): what ``set_state`` puts back into a
        vector env made with the same options (a training checkpoint)."""
        vector = self.vector
        arrays = {name: getattr(vector, name).copy() for name in STATE_ARRAYS}
        arrays["failure"] = np.array([list(FAILURES).index(f) for f in vector._failure])
        # The tasks drawn ahead for autoresets (pkm_gym.tasks.task_bank), in the order taken.
        arrays["bank_starts"] = vector._bank._starts.copy()
        arrays["bank_goals"] = vector._bank._goals.copy()
        arms = vector._arm_rngs
        record = {
            "rng": generator_state(vector._rng),
            "arm_rngs": None if arms is None else [generator_state(rng) for rng in arms],
            "started": bool(vector._started),
        }
        return record, arrays

    def set_state(self, record: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Put back what ``state`` gave (ValueError if its arrays are of other shapes)."""
        vector = self.vector
        for name in STATE_ARRAYS:
            current = getattr(vector, name)
            if arrays[name].shape != current.shape:
                raise ValueError(f"the checkpoint's {name} has shape {arrays[name].shape}")
            current[...] = arrays[name]
        codes = arrays["failure"].astype(int)
        if codes.shape != (self.num_envs,) or not np.isin(codes, range(len(FAILURES))).all():
            raise ValueError("the checkpoint's failure codes are not the vector env's")
        vector._failure = FAILURES[codes]
        bank = vector._bank
        bank.clear()  # a checkpoint from before the bank has none
        if "bank_goals" in arrays:
            starts, goals = arrays["bank_starts"], arrays["bank_goals"]
            joints = bank._goals.shape[1]
            if starts.shape != goals.shape or starts.ndim != 2 or goals.shape[1] != joints:
                raise ValueError(f"the checkpoint's task bank has shape {goals.shape}")
            bank._starts, bank._goals = starts.astype(float), goals.astype(float)
        vector._rng = generator_from_state(record["rng"])
        arms = record["arm_rngs"]
        vector._arm_rngs = None if arms is None else [generator_from_state(s) for s in arms]
        vector._started = bool(record["started"])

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
