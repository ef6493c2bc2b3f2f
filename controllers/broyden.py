"""Broyden baseline (Jagersand, Fuentes and Nelson 1997, "Experimental evaluation of
uncalibrated visual servoing for precision manipulation", ICRA): the same exploration,
then the rank-one secant update of J and a Gauss-Newton step."""

from __future__ import annotations

from functools import partial

import gymnasium as gym
import numpy as np

from pkm_gym.measurement import Measurement, ServoSpec

from .base import Controller
from .exploration import Exploration
from .step_laws import gauss_newton_step
from .visibility import HiddenFeatures, common_rows


def broyden_update(
    jacobian: np.ndarray, w: np.ndarray, ds: np.ndarray, rate: float = 1.0
) -> np.ndarray:
    """J + rate (ds - J w) w^T / (w^T w): the smallest change of J (Frobenius norm) that
    explains the measured feature change ``ds`` (px) across the move ``w`` (rad)."""
    squared = float(w @ w)
    if squared == 0.0:
        return jacobian
    return jacobian + rate * np.outer(ds - jacobian @ w, w) / squared


class BroydenController(Controller):
    """Exploration, then Gauss-Newton steps on a Broyden-updated Jacobian.

    Parameters: gain (multiplies the step), damping (px/rad), rate (Broyden relaxation in
    (0, 1]), min_move (rad: moves shorter than this do not update J, since their feature
    change is mostly higher-order terms and noise), explore_step, explore_return and
    explore_progress as for ``pkm``; like pkm's, exploration keeps the features in view.
    Hidden features (``on_lost="continue"``): the update changes only the rows measured
    before and after the move; steps take a hidden row's error from its estimate
    (``HiddenFeatures``), leaving out a row of J never measured (hidden while
    exploring), and a feature that reappears without one starts a new exploration.
    """

    name = "broyden"

    def __init__(
        self,
        spec_or_env: ServoSpec | gym.Env,
        gain: float = 1.0,
        damping: float = 10.0,
        rate: float = 1.0,
        min_move: float = 1e-6,
        explore_step: float | None = None,
        explore_return: bool = False,
        explore_progress: bool = True,
    ) -> None:
        super().__init__(spec_or_env)
        if gain <= 0 or damping < 0 or not 0 < rate <= 1 or min_move < 0:
            raise ValueError("need gain > 0, damping >= 0, 0 < rate <= 1, min_move >= 0")
        self.gain, self.damping, self.rate = float(gain), float(damping), float(rate)
        self.min_move = float(min_move)
        self.explore_progress = bool(explore_progress)
        self.exploration = Exploration(
            self._q_low,
            self._q_high,
            self.max_step if explore_step is None else float(explore_step),
            explore_return,
            image_size=self.spec.image_size,
        )

    def _reset(self, m: Measurement) -> None:
        self.phase = "explore"
        self.jacobian_estimate = None
        self.exploration.start(m.features_px, m.q, m.visible_rows)
        self._previous: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None = None
        self._unmeasured = np.zeros(m.features_px.size, dtype=bool)
        self._hidden = HiddenFeatures()

    def _act(self, m: Measurement) -> np.ndarray:
        s, q, rows = m.features_px, m.q, m.visible_rows
        if self.phase == "explore":
            move = self.exploring_move(self.exploration, m, self.damping, self.explore_progress)
            if move is not None:
                return self.to_action(move)
            self.jacobian_estimate = self.exploration.jacobian()
            self._unmeasured = self.exploration.unmeasured()
            self.phase = "servo"
        elif self._previous is not None:
            w = q - self._previous[1]
            if np.linalg.norm(w) > self.min_move:
                self._update(w, s - self._previous[0], common_rows(self._previous[2], rows))
        if self._unmeasured.any() and (rows is None or (rows & self._unmeasured).any()):
            self.log("feature reappeared: re-explore")
            self.phase = "explore"
            self._unmeasured[:] = False
            self.exploration.start(s, q, rows)
            return self.to_action(self.exploration.next_move())
        self._previous = (s, q, rows)
        estimate = self._hidden.features(s, q, rows, self.jacobian_estimate)
        error = m.goal_px - estimate
        law = partial(gauss_newton_step, gain=self.gain, damping=self.damping)
        known = ~self._unmeasured if self._unmeasured.any() else None
        return self.to_action(self.limited_step(law, self.jacobian_estimate, error, q, known))

    def _update(self, w: np.ndarray, ds: np.ndarray, rows: np.ndarray | None) -> None:
        """Broyden update of the rows measured at both ends of move ``w`` (None: all)."""
        if rows is None:
            self.jacobian_estimate = broyden_update(self.jacobian_estimate, w, ds, self.rate)
            return
        self.jacobian_estimate[rows] = broyden_update(
            self.jacobian_estimate[rows], w, ds[rows], self.rate
        )
