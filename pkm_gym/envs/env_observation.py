"""The single env's observation, reward and info from the features of its latest
measurement (``EnvFeatures``): the numbers a learner and the benchmark see."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from pkm_gym.envs.options import EnvOptions
from pkm_gym.envs.pose_error import PoseFrame
from pkm_gym.envs.reward import FeatureReward, charge_failures
from pkm_gym.envs.spaces import error_observation


class EnvObservation:
    """The part of ``PKMEnv`` that turns the features it measured into the observation,
    the reward and the info."""

    # What it reads of the env (``PKMEnv.__init__`` and ``reset`` set them):
    options: EnvOptions
    data: mujoco.MjData
    reward_fn: FeatureReward
    n_points: int
    n_features: int
    success_px: float
    active: np.ndarray
    failure_reward: float
    q_goal: np.ndarray
    goal_px: np.ndarray
    features_px: np.ndarray
    privileged_seconds: float
    _goal_data: mujoco.MjData
    _pose_frame: PoseFrame
    _q_norm: list[tuple[float, float]]
    _kinematic: bool
    _desired32: np.ndarray
    _inverse_scale: list[float]
    _all_visible: np.ndarray
    _ones: list[float]
    _visible: list[float]
    _achieved: list[float]
    _feature_frame: Callable[[mujoco.MjData], np.ndarray]  # EnvRendering's
    feature_jacobian: Callable[[], np.ndarray]  # EnvFeatures'

    def _observation(self, q: list[float]) -> dict[str, np.ndarray]:
        """The observation at the controlled joints' angles ``q`` (rad) and the features
        ``_set_features`` stored."""
        q_norm = [
            angle * gain - offset for angle, (gain, offset) in zip(q, self._q_norm, strict=True)
        ]
        if not self._kinematic:  # the dynamics may overshoot a limit
            q_norm = [min(max(value, -1.0), 1.0) for value in q_norm]
        observation = np.array(self._achieved + q_norm + self._visible, dtype=np.float32)
        obs = {
            "observation": observation,
            "achieved_goal": observation[: self.n_features].copy(),
            "desired_goal": self._desired32.copy(),
        }
        if self.options.error_obs:
            achieved = np.array(self._achieved)
            obs["error"] = error_observation(achieved, self._desired32, self.reward_fn.scale)
        if self.options.image_obs:
            obs["image"] = self._feature_frame(self.data)
        return obs

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """Dense: minus the RMS point error in normalised image units; sparse: -1 where the
        RMS point error exceeds ``success_px``, else 0; log: -log(1 + RMS px) / log 101;
        plus ``failure_reward`` where ``info`` (one info dict, or one per transition)
        says the step ended in a failure. Works on batches."""
        reward = self.reward_fn(achieved_goal, desired_goal)
        return charge_failures(reward, info, self.failure_reward)

    def _set_features(self, features: list[float], visible: np.ndarray) -> None:
        self.features_px = np.array(features)
        if visible is self._all_visible:  # every point inside: normalised within [-1, 1]
            self._visible = self._ones
            self._achieved = [
                px * s - 1.0 for px, s in zip(features, self._inverse_scale, strict=True)
            ]
        else:
            self._visible = visible.astype(float).tolist()
            self._achieved = self.reward_fn.normalise(self.features_px).tolist()

    def _info(self, failure: str | None, clipped: bool, rms_px: float) -> dict[str, Any]:
        """``rms_px``: the RMS point error of the observation's normalised features, the
        number ``compute_reward`` sees."""
        if self._visible is self._ones:  # every point seen (``_set_features``)
            hidden, any_hidden = np.zeros(self.n_points, dtype=bool), False
        else:
            hidden = np.array(self._visible) == 0.0
            any_hidden = bool(hidden.any())
        info: dict[str, Any] = {
            "features_px": self.features_px.reshape(-1, 2).copy(),
            "goal_px": self.goal_px.reshape(-1, 2).copy(),
            "hidden": hidden,
            "rms_px": rms_px,
            "is_success": failure is None and rms_px <= self.success_px and not any_hidden,
            "failure": failure,
            "joint_limit": clipped,
        }
        if self.options.privileged_info:
            start = time.perf_counter()
            info["privileged_jacobian"] = self.feature_jacobian()
            info["privileged_q"] = self.data.qpos[self.active]
            info["privileged_q_goal"] = self.q_goal[self.active]
            info["privileged_pose_error"] = self._pose_frame.error(self.data, self._goal_data)
            self.privileged_seconds += time.perf_counter() - start
        return info
