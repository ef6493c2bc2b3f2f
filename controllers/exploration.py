"""Exploratory Jacobian estimate (report, sections 2.2.2 and 3.1): perturb each joint in
turn by a known displacement, measure the feature change, and return."""

from __future__ import annotations

import numpy as np


class Exploration:
    """Plans the exploratory moves and fits the Jacobian (px/rad) to what they measured.

    Joint ``i`` moves by ``+delta`` (or ``-delta`` when that keeps it further from its
    limits), then, with ``return_to_start``, back again; that is 2n env steps (n without
    return). Every move, return moves included, is one pair (measured joint displacement
    w, feature change ds), and J is the least-squares fit of ds = J w over all pairs, so
    clipping at a limit or imperfect tracking is measured rather than assumed.
    """

    def __init__(
        self,
        q_low: np.ndarray,
        q_high: np.ndarray,
        delta: float,
        return_to_start: bool = True,
    ) -> None:
        if delta <= 0:
            raise ValueError(f"exploration step must be > 0 rad, got {delta}")
        self.q_low, self.q_high = np.asarray(q_low, float), np.asarray(q_high, float)
        self.n_joints = len(self.q_low)
        self.delta = float(delta)
        self.return_to_start = bool(return_to_start)
        self._plan: list[np.ndarray] = []
        self._moves: list[np.ndarray] = []
        self._changes: list[np.ndarray] = []
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def n_steps(self) -> int:
        """Env steps one exploration takes."""
        return self.n_joints * (2 if self.return_to_start else 1)

    def start(self, s: np.ndarray, q: np.ndarray) -> None:
        """Begin at features ``s`` (px) and joint angles ``q`` (rad)."""
        self._plan, self._moves, self._changes = [], [], []
        self._last = (np.asarray(s, float).copy(), np.asarray(q, float).copy())
        for i in range(self.n_joints):
            room_up, room_down = self.q_high[i] - q[i], q[i] - self.q_low[i]
            move = np.zeros(self.n_joints)
            move[i] = self.delta if room_up >= room_down else -self.delta
            self._plan.append(move)
            if self.return_to_start:
                self._plan.append(-move)

    @property
    def done(self) -> bool:
        return self._last is not None and not self._plan

    def next_move(self) -> np.ndarray:
        """The joint displacement (rad) to command now."""
        if not self._plan:
            raise RuntimeError("exploration has no moves left; call start() first")
        return self._plan.pop(0)

    def observe(self, s: np.ndarray, q: np.ndarray) -> None:
        """Record the features (px) and joint angles (rad) reached by the last move."""
        if self._last is None:
            raise RuntimeError("call start() before observe()")
        s, q = np.asarray(s, float), np.asarray(q, float)
        self._moves.append(q - self._last[1])
        self._changes.append(s - self._last[0])
        self._last = (s.copy(), q.copy())

    def jacobian(self) -> np.ndarray:
        """Least-squares Jacobian (m, n) px/rad from the recorded moves."""
        moves, changes = np.array(self._moves), np.array(self._changes)
        if len(moves) == 0:
            raise RuntimeError("no exploratory moves recorded")
        solution, *_ = np.linalg.lstsq(moves, changes, rcond=None)
        return solution.T
