"""Leaving a local minimum that a joint limit holds (report, section 3.2.1: "the system
can respond by temporarily increasing the gain so as to escape the attraction domain of
the local minimum"). A gain boost along a fixed direction is clipped by the limit that
made the minimum; a sweep instead drives one joint at full speed through its free range
while the other joints keep descending, until the descent itself points the way of the
sweep (the ridge between the two basins is crossed) or the error falls below the one it
left."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .joint_limits import pushing_out, step_within_limits
from .visibility import border_distance

#: ``law(J, e)``: a joint step (rad) for Jacobian J (px/rad) and image error e (px).
Law = Callable[[np.ndarray, np.ndarray], np.ndarray]


class LimitSweep:
    """Plans and runs sweeps out of a limit-held local minimum.

    ``start`` is called at a stall with the unconstrained descent step (rad); the
    candidates, in order, are: each joint that step pushes into a limit, driven away
    from it; then every other joint, first toward the end of its range with more room,
    then the other way. Each candidate is tried once per episode (``reset``).

    While sweeping, joint ``i`` moves by ``direction * max_step`` each step and the other
    joints take the limit-aware descent step on the error with joint ``i`` left out. The
    sweep ends (``step`` returns None) after at least ``min_steps`` steps once the error
    is below ``(1 - margin)`` times the error at the stall, or the descent on all joints
    moves joint ``i`` the sweep's way while the error falls; and in any case when joint
    ``i`` reaches its other limit or after ``max_steps`` steps, or, given
    ``image_size`` (px), when the step would bring a point (as the Jacobian predicts it)
    within ``border_px`` of the image border.

    Units: joint angles and steps rad, errors px.
    """

    def __init__(
        self,
        q_low: np.ndarray,
        q_high: np.ndarray,
        max_step: float,
        min_steps: int = 4,
        max_steps: int = 60,
        margin: float = 0.2,
        tolerance: float = 1e-3,
        image_size: tuple[int, int] | None = None,
        border_px: float = 20.0,
    ) -> None:
        if max_step <= 0 or min_steps < 1 or max_steps < min_steps or not 0 <= margin < 1:
            raise ValueError("need max_step > 0, 1 <= min_steps <= max_steps, 0 <= margin < 1")
        self.q_low, self.q_high = np.asarray(q_low, float), np.asarray(q_high, float)
        self.max_step = float(max_step)
        self.min_steps, self.max_steps = int(min_steps), int(max_steps)
        self.margin, self.tolerance = float(margin), float(tolerance)
        self.image_size, self.border_px = image_size, float(border_px)
        self.reset()

    def reset(self) -> None:
        """Forget the candidates tried (a new episode)."""
        self.tried: set[tuple[int, float]] = set()
        self.active: tuple[int, float] | None = None
        self._steps, self._start_cost, self._last_cost = 0, 0.0, 0.0

    def candidates(self, q: np.ndarray, descent: np.ndarray) -> list[tuple[int, float]]:
        """(joint, direction +-1) in the order ``start`` tries them, untried ones only."""
        blocked = pushing_out(descent, q, self.q_low, self.q_high, self.tolerance)
        order = [(int(j), -float(np.sign(descent[j]))) for j in np.flatnonzero(blocked)]
        room_up, room_down = self.q_high - q, q - self.q_low
        for j in np.flatnonzero(~blocked):
            first = 1.0 if room_up[j] >= room_down[j] else -1.0
            order += [(int(j), first), (int(j), -first)]
        return [c for c in order if c not in self.tried and self._room(q, c) > self.max_step]

    def _room(self, q: np.ndarray, candidate: tuple[int, float]) -> float:
        joint, direction = candidate
        if direction > 0:
            return float(self.q_high[joint] - q[joint])
        return float(q[joint] - self.q_low[joint])

    def start(self, q: np.ndarray, descent: np.ndarray, cost: float) -> bool:
        """Begin the next untried sweep from joint angles ``q`` (rad) at error ``cost``
        (px), given the unconstrained descent step ``descent`` (rad); False when every
        candidate was tried."""
        options = self.candidates(np.asarray(q, float), np.asarray(descent, float))
        if not options:
            self.active = None
            return False
        self.active = options[0]
        self.tried.add(self.active)
        self._steps, self._start_cost, self._last_cost = 0, float(cost), float(cost)
        return True

    def step(
        self,
        q: np.ndarray,
        jacobian: np.ndarray,
        error: np.ndarray,
        law: Law,
        features: np.ndarray | None = None,
    ) -> np.ndarray | None:
        """The sweep's joint step (rad) at ``q`` with estimated Jacobian ``jacobian``
        (px/rad) and image error ``error`` (px), or None when the sweep is over (then
        ``active`` is None). The other joints take ``law``'s step, within the limits, on
        the error left after the swept joint's predicted move, each stopped at its limit.
        ``features`` (px, the
        rows of ``jacobian``) are needed for the image-border test."""
        if self.active is None:
            return None
        joint, direction = self.active
        q = np.asarray(q, float)
        cost = float(np.linalg.norm(error))
        falling = cost < self._last_cost
        self._last_cost = cost
        if self._steps >= self.min_steps:
            descent = step_within_limits(law, jacobian, error, q, self.q_low, self.q_high)
            lower = cost < (1.0 - self.margin) * self._start_cost
            if lower or (falling and descent[joint] * direction > 0):
                self.active = None
                return None
        room = self._room(q, self.active)
        if self._steps >= self.max_steps or room <= self.tolerance:
            self.active = None
            return None
        self._steps += 1
        swept = direction * min(self.max_step, room)
        others = np.array(jacobian, float)
        others[:, joint] = 0.0
        rest = error - jacobian[:, joint] * swept
        step = step_within_limits(law, others, rest, q, self.q_low, self.q_high)
        largest = float(np.max(np.abs(step), initial=0.0))
        if largest > self.max_step:
            step = step * (self.max_step / largest)
        step = np.clip(step, self.q_low - q, self.q_high - q)  # stop at a limit
        step[joint] = swept
        if self.image_size is not None and features is not None:
            predicted = features + jacobian @ step
            if np.min(border_distance(predicted, self.image_size)) < self.border_px:
                self.active = None
                return None
        return step
