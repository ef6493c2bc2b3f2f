"""The limits a real arm must never see broken, enforced at the boundary whatever a
controller outputs: no joint moves more than ``max_step`` rad in one command, no command
ends past a joint limit, and a non-finite command moves nothing."""

from __future__ import annotations

import numpy as np

from pkm_gym.hardware.protocols import JointArm
from pkm_gym.measurement import commanded_angles


class LimitedArm:
    """``arm`` behind its limits. ``command(action)`` takes a controller's action
    (action 1 = ``max_step`` rad, as in the envs) and sends the arm the displacement that
    stays within the step bound and the joint limits, the envs' rule
    (``measurement.commanded_angles``): each joint's action clipped to [-1, 1], then the
    target clipped to [q_low, q_high]. ``refusals`` counts
    non-finite commands (sent as no motion), ``clipped`` commands cut at a limit."""

    def __init__(self, arm: JointArm) -> None:
        self.arm = arm
        self.q_low = np.asarray(arm.q_low, dtype=float)
        self.q_high = np.asarray(arm.q_high, dtype=float)
        self.max_step = float(arm.max_step)
        if not (np.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"the arm's max_step must be a positive rad, got {arm.max_step}")
        if self.q_low.shape != self.q_high.shape or not np.all(self.q_low < self.q_high):
            raise ValueError("the arm's joint limits need q_low < q_high for every joint")
        self.refusals = self.clipped = 0

    def read_joints(self) -> np.ndarray:
        q = np.asarray(self.arm.read_joints(), dtype=float)
        if q.shape != self.q_low.shape or not np.all(np.isfinite(q)):
            raise ValueError(f"the arm read {q.tolist()}: not {self.q_low.size} finite angles")
        return q

    def displacement(self, action: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, bool]:
        """The displacement (rad) ``command`` sends from ``q`` for ``action``, and whether
        a joint limit cut it."""
        action = np.asarray(action, dtype=float)
        if action.shape != self.q_low.shape:
            raise ValueError(f"an action for {self.q_low.size} joints, got shape {action.shape}")
        if not np.all(np.isfinite(action)):
            return np.zeros_like(q), False
        inside, cut = commanded_angles(q, action, self.max_step, self.q_low, self.q_high)
        return inside - q, bool(cut.any())

    def command(self, action: np.ndarray) -> np.ndarray:
        """Move the arm for ``action`` within its limits; the displacement sent, rad."""
        if not np.all(np.isfinite(np.asarray(action, dtype=float))):
            self.refusals += 1
        dq, clipped = self.displacement(action, self.read_joints())
        self.clipped += clipped
        self.arm.move_joints(dq)
        return dq
