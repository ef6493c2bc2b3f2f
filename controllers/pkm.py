"""The report's PKM controller (section 3): explore, then track the features and the
Jacobian with a Kalman filter and descend the image error; re-explore after crossing a
singularity, and leave a local minimum by sweeping a joint through its free range or by
a gain boost. Measured reasons for the defaults: ``docs/design-checks.md``."""

from __future__ import annotations

from functools import partial

import gymnasium as gym
import numpy as np

from pkm_gym.measurement import Measurement, ServoSpec

from .base import Controller, fit_to_step
from .escapes import LimitSweep
from .exploration import Exploration
from .joint_limits import pushing_out
from .kalman import DecoupledFeatureJacobianFilter, FeatureJacobianFilter
from .stall import StallWatch
from .step_laws import (
    boxed_gauss_newton_step,
    boxed_step,
    gauss_newton_step,
    gradient_step,
    split_step,
)
from .visibility import border_distance

LAWS = ("gauss-newton", "gradient")
BORDER_PX = 20.0  # px: how near the image border a box step may bring a point
ESCAPES = ("auto", "boost", "sweep", "limits", "boost-sweep")
KALMAN_FILTERS = {"decoupled": DecoupledFeatureJacobianFilter, "filterpy": FeatureJacobianFilter}


def orientation_sign(previous: np.ndarray, jacobian: np.ndarray) -> float:
    """Sign of det(J_prev^T J) (+1, -1, or 0) for the estimates before and after one
    step. For square J it is the sign of det J_prev * det J, so -1 is the report's test,
    a change in the sign of det J. With m > n features the same product is the
    orientation of the new tangent plane seen through the old one: for a small step it
    can turn negative only if J passed through a rank-deficient (fold) configuration."""
    return float(np.sign(np.linalg.det(previous.T @ jacobian)))


class PKMController(Controller):
    """Exploration + Kalman filter + gradient (or Gauss-Newton) steps.

    Parameters (angles rad, features px):
      law: ``"gauss-newton"`` (least-squares step on the estimated J) or ``"gradient"``
        (the report's J^T law with a line-search gain, see ``gradient_step``).
      gain: multiplies the law's step.
      damping: Levenberg damping of the Gauss-Newton step, px/rad.
      split: arm/wrist split of section 3.2.1 (only with 6 joints); "auto" uses it with
        the gradient law, where it helps, and not with Gauss-Newton, which solves for all
        joints at once.
      alpha, beta, beta_s: the Kalman filter's Var(r) = alpha I (px^2) and
        Var(v) = diag(beta_s I (px^2), beta I ((px/rad)^2)); ``beta_s=None`` is the
        report's single beta.
      jacobian_variance: initial variance of each Jacobian entry after exploring.
      explore_step: exploratory joint displacement (default: the action bound).
      explore_return: return each joint after perturbing it (the report's procedure).
      explore_progress: add to each perturbation the Gauss-Newton step on the joints
        explored so far, so exploring moves also head for the goal (not in the report).
      reexplore: re-explore when a singularity was crossed: ``orientation_sign`` of
        consecutive estimates is -1. With square J (m = n) this is the report's test.
      reexplore_overdetermined: apply it with more features than joints too, where it
        also needs the step just taken to have failed to reduce the error, as a step
        across a fold does. Off by default: a map from n joints to m > n features is
        rank-deficient only on a set of codimension m - n + 1 (3 for 8 features and 6
        joints), which a path generically misses, so there the sign flips come from
        the estimate's weakest direction.
      boost_after: steps without a new best error (by 1 %) that count as a local minimum.
      kalman: ``"decoupled"`` (one small filter shared by all features, fast) or
        ``"filterpy"`` (the full filter; the same numbers, ~6x slower per update).
      keep_in_view: exploration shortens or undoes moves that would carry features out
        of the image (see ``Exploration``).
      boost_steps: full-length steps taken along ``_escape_direction`` once it fires
        (the gain is then unbounded: the step is the action bound).
      escape: what a stall (``boost_after``) starts. ``"sweep"``: a
        ``controllers.escapes.LimitSweep``, one joint driven at the action bound
        through its free range (first a joint the descent pushes into a limit, away
        from it; then the others, each way once per episode) while the other joints
        keep descending, until the descent turns the sweep's way, the error drops, the
        joint reaches its other limit, or a point would come near the image border.
        ``"limits"``: a sweep only when the descent pushes a joint into a limit.
        ``"boost-sweep"``: the boost at the first stall, sweeps at later ones.
        ``"boost"``: the boost only. ``"auto"``: ``"sweep"`` with the Gauss-Newton law,
        ``"limits"`` with the gradient law. A stall with no sweep left to try boosts.
      sweep_steps: the most steps of one sweep (each moves the swept joint by the
        action bound, rad).
      settle_px: an RMS point error (px) at or below which a stall is the goal reached,
        not a local minimum: no escape then (with an env that does not end an episode
        at success, the controller holds the goal).
      box_step: solve the servo step within the action bound (``boxed_step``: joints
        that would exceed it are held at the bound and the others solved again)
        instead of scaling the law's whole step down into it. Not with ``split``.

    Hidden features (the env's ``on_lost="continue"``): the filter corrects only the
    rows measured and predicts the others, and steps and the stall test take the hidden
    rows' error from that prediction (steps on the measured rows alone can settle where
    the visible markers match the goal and the hidden one does not). A feature
    hidden during exploration has no measured row of J: it is left out of the steps,
    and when it reappears the controller re-explores.
    """

    name = "pkm"

    # Over 80 lines: it only checks and stores the parameters the class docstring lists.
    def __init__(
        self,
        spec_or_env: ServoSpec | gym.Env,
        law: str = "gauss-newton",
        gain: float = 1.0,
        damping: float = 5.0,
        split: bool | str = "auto",
        alpha: float = 0.01,
        beta: float = 30.0,
        beta_s: float | None = 0.0,
        jacobian_variance: float = 1000.0,
        explore_step: float | None = None,
        explore_return: bool = False,
        reexplore: bool = True,
        reexplore_overdetermined: bool = False,
        boost_after: int = 12,
        boost_steps: int = 3,
        keep_in_view: bool = True,
        kalman: str = "decoupled",
        explore_progress: bool = True,
        escape: str = "auto",
        sweep_steps: int = 60,
        settle_px: float = 1.0,
        box_step: bool = True,
    ) -> None:
        super().__init__(spec_or_env)
        if law not in LAWS:
            raise ValueError(f"law must be one of {LAWS}, got {law!r}")
        if split not in (True, False, "auto"):
            raise ValueError(f"split must be True, False or 'auto', got {split!r}")
        if split is True and self.n_joints != 6:
            raise ValueError("the arm/wrist split needs 6 joints")
        if gain <= 0 or damping < 0 or boost_after < 2 or boost_steps < 0:
            raise ValueError("need gain > 0, damping >= 0, boost_after >= 2, boost_steps >= 0")
        if not settle_px >= 0:
            raise ValueError(f"settle_px must be >= 0 px, got {settle_px}")
        # The stall test's cost is |e| over the 2k features: RMS px * sqrt(k).
        self._settle_cost = float(settle_px) * float(np.sqrt(self.spec.n_points))
        if escape not in ESCAPES:
            raise ValueError(f"escape must be one of {ESCAPES}, got {escape!r}")
        self.law = law
        self.box_step = bool(box_step)
        self._image_size = self.spec.image_size if keep_in_view else None
        # The gradient law stalls on its way down as well: a sweep at every stall
        # throws it off (docs/design-checks.md), so it sweeps only out of a limit.
        self.escape = (
            ("sweep" if law == "gauss-newton" else "limits") if escape == "auto" else escape
        )
        self.sweep = LimitSweep(
            self._q_low,
            self._q_high,
            self.max_step,
            max_steps=sweep_steps,
            image_size=self._image_size,
        )
        self.nominal_gain = float(gain)
        self.gain = self.nominal_gain
        self.damping = float(damping)
        if law == "gradient":
            self._law = partial(gradient_step, gain=self.nominal_gain)
        else:
            self._law = partial(gauss_newton_step, gain=self.nominal_gain, damping=self.damping)
        self.split = self.n_joints == 6 and (
            split is True or (split == "auto" and law == "gradient")
        )
        self.reexplore = bool(reexplore)
        self.reexplore_overdetermined = bool(reexplore_overdetermined)
        self.explore_progress = bool(explore_progress)
        self.boost_after, self.boost_steps = int(boost_after), int(boost_steps)
        self._watch = StallWatch(self.boost_after)
        self.jacobian_variance = float(jacobian_variance)
        self.exploration = Exploration(
            self._q_low,
            self._q_high,
            self.max_step if explore_step is None else float(explore_step),
            explore_return,
            image_size=self._image_size,
        )
        n_features = self.spec.n_features
        self._square = n_features == self.n_joints
        if kalman not in KALMAN_FILTERS:
            raise ValueError(f"kalman must be one of {tuple(KALMAN_FILTERS)}, got {kalman!r}")
        self.filter = KALMAN_FILTERS[kalman](n_features, self.n_joints, alpha, beta, beta_s)

    # ----- steps ------------------------------------------------------------------------
    def _law_step(
        self, jacobian: np.ndarray, error: np.ndarray, box: bool | None = None
    ) -> np.ndarray:
        if self.split:
            return split_step(jacobian, error, self._law)
        if not (self.box_step if box is None else box):
            return self._law(jacobian, error)
        if self.law == "gradient":
            return boxed_step(self._law, jacobian, error, self.max_step)
        return boxed_gauss_newton_step(
            jacobian, error, self.max_step, self.nominal_gain, self.damping
        )

    def _start_exploring(self, s: np.ndarray, q: np.ndarray, rows: np.ndarray | None):
        self.phase = "explore"
        self.exploration.start(s, q, rows)
        return self.exploration.next_move()

    # ----- interface ----------------------------------------------------------------------
    def _reset(self, m: Measurement) -> None:
        self.jacobian_estimate = None
        self._previous_q: np.ndarray | None = None
        self._watch.reset()
        self._boost_left = 0
        self.sweep.reset()
        self._boosted = False
        self.gain = self.nominal_gain
        self.phase = "explore"
        self._unmeasured = np.zeros(m.features_px.size, dtype=bool)
        self.exploration.start(m.features_px, m.q, m.visible_rows)

    def _act(self, m: Measurement) -> np.ndarray:
        s, q, rows = m.features_px, m.q, m.visible_rows
        previous = None
        if self.phase == "explore":
            move = self.exploring_move(self.exploration, m, self.damping, self.explore_progress)
            if move is not None:
                return self.to_action(move)
            self.filter.start(s, self.exploration.jacobian(), self.jacobian_variance)
            self._unmeasured = self.exploration.unmeasured()
            self._watch.reset()
        else:
            self.filter.update(q - self._previous_q, s, rows)
            previous = self.jacobian_estimate
        self.jacobian_estimate = self.filter.jacobian
        self._previous_q = q

        goal = m.goal_px
        error = goal - s
        if rows is not None:  # hidden rows: the filter's prediction
            error = np.where(rows, error, goal - self.filter.features)
        if self._unmeasured.any() and (rows is None or (rows & self._unmeasured).any()):
            self.log("feature reappeared: re-explore")
            return self.to_action(self._start_exploring(s, q, rows))
        cost = float(np.linalg.norm(error))
        watching = self._square or (
            self.reexplore_overdetermined
            and self._watch.last is not None
            and cost >= self._watch.last
        )
        if (
            self.reexplore
            and watching
            and previous is not None
            and orientation_sign(previous, self.jacobian_estimate) < 0
        ):
            self.log("singularity: re-explore")
            return self.to_action(self._start_exploring(s, q, rows))
        self._watch.add(cost, q)
        known = ~self._unmeasured if self._unmeasured.any() else None
        if self.sweep.active is not None:
            swept = self._sweep_step(q, s, error, known)
            if swept is not None:
                return self.to_action(fit_to_step(swept, self.max_step))
            self._watch.reset()  # the sweep ended: a fresh stall test
        step = self._servo_step(s, error, q, known)
        if self._boost_left == 0 and self._stalled():
            swept = self._start_sweep(q, s, error, known, cost)
            if swept is not None:
                self._watch.reset()
                return self.to_action(fit_to_step(swept, self.max_step))
            self.log("local minimum: gain boost")
            self._boost_left = self.boost_steps
            self._boost_direction = self._escape_direction()
        if self._boost_left > 0:
            self._boost_left -= 1
            self.phase = "boost"
            self._watch.reset()
            step = self._boost_direction * self.max_step
            self.gain = float("inf")
        else:
            self.phase = "servo"
            self.gain = self.nominal_gain
        return self.to_action(fit_to_step(step, self.max_step))

    def _servo_step(
        self, s: np.ndarray, error: np.ndarray, q: np.ndarray, known: np.ndarray | None
    ) -> np.ndarray:
        """The law's step (rad) within the joint limits. A box step (``box_step``) that
        would bring a point within ``BORDER_PX`` plus the largest predicted point shift
        (px) of the image border (or, already nearer, nearer than it is by that shift:
        the estimate may be wrong by as much as the shift) is replaced by the scaled
        step, whose image path is the straight line the linear model predicts."""
        jacobian = self.jacobian_estimate
        step = self.limited_step(self._law_step, jacobian, error, q, known)
        if not self.box_step or self._image_size is None:
            return step
        now = float(border_distance(s, self._image_size).min())
        shift = jacobian @ fit_to_step(step, self.max_step)
        after = float(border_distance(s + shift, self._image_size).min())
        largest_shift = float(np.max(np.linalg.norm(shift.reshape(-1, 2), axis=1)))
        if after >= min(BORDER_PX, now) + largest_shift:
            return step
        return self.limited_step(partial(self._law_step, box=False), jacobian, error, q, known)

    def _rows(self, error: np.ndarray, known: np.ndarray | None):
        jacobian = self.jacobian_estimate
        return (jacobian, error) if known is None else (jacobian[known], error[known])

    def _start_sweep(
        self,
        q: np.ndarray,
        s: np.ndarray,
        error: np.ndarray,
        known: np.ndarray | None,
        cost: float,
    ) -> np.ndarray | None:
        """At a stall: begin a ``LimitSweep`` when ``escape`` asks for one ("limits":
        only when the unconstrained step is blocked by a limit) and return its first
        step (rad); None to boost instead."""
        if self.escape == "boost":
            return None
        if self.escape == "boost-sweep" and not self._boosted:
            self._boosted = True
            return None
        jacobian, rows_error = self._rows(error, known)
        descent = self._law_step(jacobian, rows_error)
        tolerance = self.sweep.tolerance
        blocked = pushing_out(descent, q, self._q_low, self._q_high, tolerance)
        if self.escape == "limits" and not blocked.any():
            return None
        if not self.sweep.start(q, descent, cost):
            return None
        joint, direction = self.sweep.active
        self.log(f"local minimum: sweep joint {joint} {direction:+.0f}")
        return self._sweep_step(q, s, error, known)

    def _sweep_step(
        self, q: np.ndarray, s: np.ndarray, error: np.ndarray, known: np.ndarray | None
    ) -> np.ndarray | None:
        """The running sweep's step (rad), or None when it ended (or none runs)."""
        if self.sweep.active is None:
            return None
        jacobian, error = self._rows(error, known)
        features = s if known is None else s[known]
        step = self.sweep.step(q, jacobian, error, self._law_step, features)
        if step is not None:
            self.phase, self.gain = "sweep", self.nominal_gain
        return step

    def _escape_direction(self) -> np.ndarray:
        """Unit (max-norm) joint direction of a boost: the estimated Jacobian's weakest
        right singular vector, the direction in which a move changes the image least, so
        it climbs out of a basin by its lowest side; at a fold it points across the
        fold. Its sign continues the motion made while the error stalled."""
        _, _, rows = np.linalg.svd(self.jacobian_estimate)
        direction = rows[-1]
        drift = self._watch.drift()
        if direction @ drift < 0:
            direction = -direction
        return direction / np.max(np.abs(direction))

    def _stalled(self) -> bool:
        """No new best error (by 1 %) in the last ``boost_after`` servo steps, with the
        RMS point error above ``settle_px``: a stall below it is the goal reached."""
        return self._watch.stalled(self._settle_cost)
