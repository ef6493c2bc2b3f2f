"""Exploratory Jacobian estimate (report, sections 2.2.2 and 3.1): perturb each joint in
turn by a known displacement, measure the feature change, and return."""

from __future__ import annotations

import numpy as np

from .visibility import border_distance, common_rows


class Exploration:
    """Plans the exploratory moves and fits the Jacobian (px/rad) to what they measured.

    Joint ``i`` moves by ``+delta`` (or ``-delta`` when that keeps it further from its
    limits), then, with ``return_to_start``, back again; that is 2n env steps (n without
    return). Every move, return moves included, is one pair (measured joint displacement
    w, feature change ds), and J is the least-squares fit of ds = J w over all pairs, so
    clipping at a limit or imperfect tracking is measured rather than assumed.

    Feature rows hidden at either end of a move (``rows`` masks, see
    ``controllers.visibility``) are fitted from the other moves only; a row whose
    remaining moves do not span every joint is ``unmeasured``.

    Given ``image_size``, exploration also keeps the features in view: a perturbation is
    shortened so that the largest image shift per radian measured so far moves no point
    more than half way to the border, and without ``return_to_start`` a perturbation
    that leaves a point within ``border_px`` of the border is undone (one more step).
    """

    def __init__(
        self,
        q_low: np.ndarray,
        q_high: np.ndarray,
        delta: float,
        return_to_start: bool = True,
        image_size: tuple[int, int] | None = None,
        border_px: float = 20.0,
    ) -> None:
        if delta <= 0:
            raise ValueError(f"exploration step must be > 0 rad, got {delta}")
        self.q_low, self.q_high = np.asarray(q_low, float), np.asarray(q_high, float)
        self.n_joints = len(self.q_low)
        self.delta = float(delta)
        self.return_to_start = bool(return_to_start)
        self.image_size = image_size
        self.border_px = float(border_px)
        self._pending: list[int] = []
        self._undo: np.ndarray | None = None
        self._undoing = False
        self._awaiting = False  # a move was issued and its outcome not yet observed
        self._moves: list[np.ndarray] = []
        self._changes: list[np.ndarray] = []
        self._valid: list[np.ndarray | None] = []  # rows measured at both ends; None: all
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._last_rows: np.ndarray | None = None
        self._signs = np.ones(self.n_joints)

    def start(self, s: np.ndarray, q: np.ndarray, rows: np.ndarray | None = None) -> None:
        """Begin at features ``s`` (px) and joint angles ``q`` (rad), the rows ``rows``
        measured (None: all)."""
        q = np.asarray(q, float)
        self._pending, self._undo, self._undoing = list(range(self.n_joints)), None, False
        self._awaiting = False
        self._moves, self._changes, self._valid = [], [], []
        self._last = (np.asarray(s, float).copy(), q.copy())
        self._last_rows = rows
        self._signs = np.where(self.q_high - q >= q - self.q_low, 1.0, -1.0)

    @property
    def done(self) -> bool:
        return self._last is not None and not self._pending and self._undo is None

    def explored(self) -> np.ndarray:
        """Indices of the joints perturbed so far."""
        return np.array([j for j in range(self.n_joints) if j not in self._pending], dtype=int)

    def partial_jacobian(self) -> np.ndarray:
        """Least-squares columns (m, len(explored)) px/rad of the explored joints, from
        the moves so far (which touch no other joint)."""
        joints = self.explored()
        return self._fit(np.array(self._moves)[:, joints])

    def _validity(self) -> np.ndarray | None:
        """(moves, m) mask of the rows each move measured, or None when all were."""
        if all(valid is None for valid in self._valid):
            return None
        m = len(self._changes[0])
        return np.array([np.ones(m, bool) if v is None else v for v in self._valid])

    def _fit(self, moves: np.ndarray) -> np.ndarray:
        """Least-squares J (m, columns of ``moves``) of ds = J w; each row partly hidden
        is fitted from the moves that measured it (zero where none did)."""
        changes = np.array(self._changes)
        solution, *_ = np.linalg.lstsq(moves, changes, rcond=None)
        validity = self._validity()
        if validity is not None:
            for row in np.flatnonzero(~validity.all(axis=0)):
                keep = validity[:, row]
                solution[:, row] = 0.0
                if keep.any():
                    fit, *_ = np.linalg.lstsq(moves[keep], changes[keep, row], rcond=None)
                    solution[:, row] = fit
        return solution.T

    def unmeasured(self) -> np.ndarray:
        """Mask (m,) of the rows whose measured moves do not span every joint: their
        Jacobian rows are not known from this exploration."""
        validity = self._validity()
        if validity is None:
            return np.zeros(len(self._changes[0]) if self._changes else 0, dtype=bool)
        moves = np.array(self._moves)
        ranks = [np.linalg.matrix_rank(moves[keep]) if keep.any() else 0 for keep in validity.T]
        return np.array(ranks) < self.n_joints

    def next_move(self, progress: np.ndarray | None = None) -> np.ndarray:
        """The joint displacement (rad) to command now. ``progress`` (rad, nonzero only
        on explored joints) is added to a perturbation: the move then also heads for the
        goal, and the fit still separates the columns."""
        self._awaiting = True
        if self._undo is not None:
            move, self._undo, self._undoing = self._undo, None, True
            return move
        if not self._pending:
            raise RuntimeError("exploration has no moves left; call start() first")
        joint = self._pending.pop(0)
        move = np.zeros(self.n_joints)
        move[joint] = self._signs[joint] * self._safe_delta()
        if progress is not None:
            move = move + np.where(np.arange(self.n_joints) == joint, 0.0, progress)
        self._undoing = False
        if self.return_to_start:
            self._undo = -move
        return move

    def _safe_delta(self) -> float:
        """``delta``, shortened where the shifts measured so far say it could carry a
        point out of view."""
        if self.image_size is None or not self._moves or self._last is None:
            return self.delta
        shifts = [
            np.max(np.linalg.norm(ds.reshape(-1, 2), axis=1)) / max(np.max(np.abs(w)), 1e-12)
            for w, ds in zip(self._moves, self._measured_changes(), strict=True)
        ]
        room = float(np.min(border_distance(self._last[0], self.image_size)))
        largest_shift = max(shifts) * self.delta
        if largest_shift <= room / 2:
            return self.delta
        return self.delta * max(room / 2, 0.0) / largest_shift or self.delta / 10

    def _measured_changes(self) -> list[np.ndarray]:
        """The feature changes (px), zero in the rows a move did not measure."""
        return [
            ds if valid is None else np.where(valid, ds, 0.0)
            for ds, valid in zip(self._changes, self._valid, strict=True)
        ]

    def observe(self, s: np.ndarray, q: np.ndarray, rows: np.ndarray | None = None) -> None:
        """Record the features (px) and joint angles (rad) reached by the last move, the
        rows ``rows`` measured (None: all); nothing when no move was issued since
        ``start`` or the last ``observe``."""
        if self._last is None:
            raise RuntimeError("call start() before observe()")
        if not self._awaiting:
            return
        self._awaiting = False
        s, q = np.asarray(s, float), np.asarray(q, float)
        move = q - self._last[1]
        self._moves.append(move)
        self._changes.append(s - self._last[0])
        self._valid.append(common_rows(self._last_rows, rows))
        self._last = (s.copy(), q.copy())
        self._last_rows = rows
        near_border = (
            self.image_size is not None
            and np.min(border_distance(s, self.image_size)) < self.border_px
        )
        if near_border and self._undo is None and not self._undoing:
            self._undo = -move

    def jacobian(self) -> np.ndarray:
        """Least-squares Jacobian (m, n) px/rad from the recorded moves."""
        if not self._moves:
            raise RuntimeError("no exploratory moves recorded")
        return self._fit(np.array(self._moves))
