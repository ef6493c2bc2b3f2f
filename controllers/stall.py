"""The stall test of a servo loop in constant time per step: no new best error (by 1 %)
in the last ``window`` steps."""

from __future__ import annotations

import math
from collections import deque

import numpy as np


class StallWatch:
    """The image error costs (px) and joint angles (rad) of the steps since ``reset``:
    the last ``window`` costs, the best one before them, and the angles ``window`` steps
    back, so each step costs the same however long the loop holds the goal."""

    def __init__(self, window: int) -> None:
        self.window = int(window)
        self.reset()

    def reset(self) -> None:
        """Forget every step (a fresh stall test)."""
        self._recent: deque[float] = deque(maxlen=self.window)
        self._path: deque[np.ndarray] = deque(maxlen=self.window + 1)
        self._best_before = math.inf
        self._count = 0

    def add(self, cost: float, q: np.ndarray) -> None:
        """Record one step's cost and joint angles."""
        if len(self._recent) == self.window:
            self._best_before = min(self._best_before, self._recent[0])
        self._recent.append(cost)
        self._path.append(q)
        self._count += 1

    @property
    def last(self) -> float | None:
        """The last cost recorded, or None since the reset."""
        return self._recent[-1] if self._recent else None

    def stalled(self, settle_cost: float) -> bool:
        """More than ``window`` steps recorded, the last cost above ``settle_cost``, and
        none of the last ``window`` within 1 % of beating the best before them."""
        if self._count <= self.window or self._recent[-1] <= settle_cost:
            return False
        return min(self._recent) > 0.99 * self._best_before

    def drift(self) -> np.ndarray:
        """Joint motion (rad) over the last ``window`` steps (after ``stalled``)."""
        return self._path[-1] - self._path[0]
