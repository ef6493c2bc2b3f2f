"""An arm that moves nothing: it logs each command, to check a camera, its markers and a
controller's commands before a real arm is connected."""

from __future__ import annotations

import numpy as np


class DryRunArm:
    """Joint angles ``q`` (rad) that stay where they are (``follow=False``) or follow
    each command exactly (``follow=True``, an ideal arm); ``commands`` lists every
    displacement (rad) it was sent. Limits rad, ``max_step`` rad."""

    def __init__(
        self,
        q: np.ndarray,
        q_low: np.ndarray,
        q_high: np.ndarray,
        max_step: float,
        follow: bool = False,
    ) -> None:
        self.q = np.array(q, dtype=float)
        self.q_low, self.q_high = np.array(q_low, float), np.array(q_high, float)
        if not (self.q.shape == self.q_low.shape == self.q_high.shape):
            raise ValueError("q, q_low and q_high need one value per joint")
        if np.any(self.q < self.q_low) or np.any(self.q > self.q_high):
            raise ValueError(f"q={self.q.tolist()} rad lies outside the joint limits")
        self.max_step, self.follow = float(max_step), bool(follow)
        self.commands: list[np.ndarray] = []

    def read_joints(self) -> np.ndarray:
        return self.q.copy()

    def move_joints(self, dq: np.ndarray) -> None:
        dq = np.array(dq, dtype=float)
        if np.any(np.abs(dq) > self.max_step * (1 + 1e-12)):
            raise AssertionError(f"a command over max_step reached the arm: {dq.tolist()}")
        target = self.q + dq
        if np.any(target < self.q_low - 1e-12) or np.any(target > self.q_high + 1e-12):
            raise AssertionError(f"a command past a joint limit reached the arm: {dq.tolist()}")
        self.commands.append(dq)
        if self.follow:
            self.q = target
