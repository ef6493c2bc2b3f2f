"""Oracle image-based visual servoing baselines: they read the exact Jacobian from the
env's privileged info, which a real uncalibrated system does not have."""

from __future__ import annotations

from functools import partial

import gymnasium as gym
import numpy as np

from pkm_gym.measurement import Measurement, ServoSpec

from .base import Controller
from .step_laws import gauss_newton_step
from .visibility import HiddenFeatures


def privileged_entry(m: Measurement, key: str, controller: str) -> np.ndarray:
    """The measurement's privileged ``key`` as floats; ValueError saying the env needs
    ``privileged_info=True`` where it is missing."""
    if key not in m.privileged:
        raise ValueError(f"{controller} needs the env's privileged_info=True (no {key})")
    return np.asarray(m.privileged[key], dtype=float)


class IBVSExactController(Controller):
    """dq = gain J^+ (s_f - s) with the exact Jacobian at the current configuration
    (the measurement's ``privileged_jacobian``), scaled into the action bound. A hidden
    feature (``on_lost="continue"``) counts with its estimate (``HiddenFeatures``)."""

    name = "ibvs-exact"
    privileged = True

    def __init__(
        self, spec_or_env: ServoSpec | gym.Env, gain: float = 1.0, damping: float = 10.0
    ) -> None:
        super().__init__(spec_or_env)
        if gain <= 0 or damping < 0:
            raise ValueError("need gain > 0 and damping >= 0")
        self.gain, self.damping = float(gain), float(damping)
        self._hidden = HiddenFeatures()

    def _reset(self, m: Measurement) -> None:
        self._hidden.start()
        self.jacobian_estimate = privileged_entry(m, "privileged_jacobian", self.name)

    def _act(self, m: Measurement) -> np.ndarray:
        self.jacobian_estimate = privileged_entry(m, "privileged_jacobian", self.name)
        return self._servo_step(m)

    def _servo_step(self, m: Measurement) -> np.ndarray:
        q, rows = m.q, m.visible_rows
        estimate = self._hidden.features(m.features_px, q, rows, self.jacobian_estimate)
        error = m.goal_px - estimate
        law = partial(gauss_newton_step, gain=self.gain, damping=self.damping)
        return self.to_action(self.limited_step(law, self.jacobian_estimate, error, q))


class IBVSGoalController(IBVSExactController):
    """Feddema and Mitchell (1989): a constant Jacobian, the exact one at the goal
    configuration (the reset measurement's ``privileged_goal_jacobian``), computed once."""

    name = "ibvs-goal"

    def _reset(self, m: Measurement) -> None:
        self._hidden.start()
        self.jacobian_estimate = privileged_entry(m, "privileged_goal_jacobian", self.name)

    def _act(self, m: Measurement) -> np.ndarray:
        return self._servo_step(m)
