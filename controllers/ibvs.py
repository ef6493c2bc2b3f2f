"""Oracle image-based visual servoing baselines: they read the exact Jacobian from the
env's privileged info, which a real uncalibrated system does not have."""

from __future__ import annotations

from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from pkm_gym.controllers.base import Controller, feature_vector
from pkm_gym.controllers.step_laws import gauss_newton_step
from pkm_gym.controllers.visibility import HiddenFeatures


class IBVSExactController(Controller):
    """dq = gain J^+ (s_f - s) with the exact Jacobian at the current configuration
    (``info["privileged_jacobian"]``), scaled into the action bound. A hidden feature
    (``on_lost="continue"``) counts with its estimate (``HiddenFeatures``)."""

    name = "ibvs-exact"
    privileged = True

    def __init__(self, env: gym.Env, gain: float = 1.0, damping: float = 10.0) -> None:
        super().__init__(env)
        if gain <= 0 or damping < 0:
            raise ValueError("need gain > 0 and damping >= 0")
        self.gain, self.damping = float(gain), float(damping)
        self._hidden = HiddenFeatures()

    def _jacobian(self, info: dict[str, Any]) -> np.ndarray:
        if "privileged_jacobian" not in info:
            raise ValueError(f"{self.name} needs the env's privileged_info=True")
        return np.asarray(info["privileged_jacobian"], dtype=float)

    def reset(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        self._hidden.start()
        super().reset(obs, info)

    def _reset(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        self.jacobian_estimate = self._jacobian(info)

    def _act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        self.jacobian_estimate = self._jacobian(info)
        return self._servo_step(obs, info)

    def _servo_step(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        q, rows = self.joint_angles(obs), self.visible_rows(obs)
        estimate = self._hidden.features(feature_vector(info), q, rows, self.jacobian_estimate)
        error = feature_vector(info, "goal_px") - estimate
        law = partial(gauss_newton_step, gain=self.gain, damping=self.damping)
        return self.to_action(self.limited_step(law, self.jacobian_estimate, error, q))


class IBVSGoalController(IBVSExactController):
    """Feddema and Mitchell (1989): a constant Jacobian, the exact one at the goal
    configuration (``info["privileged_goal_jacobian"]`` at reset), computed once."""

    name = "ibvs-goal"

    def _reset(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        if "privileged_goal_jacobian" not in info:
            raise ValueError(f"{self.name} needs the env's privileged_info=True")
        self.jacobian_estimate = np.asarray(info["privileged_goal_jacobian"], dtype=float)

    def _act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        return self._servo_step(obs, info)
