"""Steps that respect the joint range: a joint at a limit that the step would push
further out is taken out of the solve (its Jacobian column zeroed) and the step is
solved again for the others, instead of being scaled down behind a joint that cannot
move."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Law = Callable[[np.ndarray, np.ndarray], np.ndarray]


def pushing_out(
    step: np.ndarray, q: np.ndarray, q_low: np.ndarray, q_high: np.ndarray, tolerance: float
) -> np.ndarray:
    """Mask of the joints at a limit (within ``tolerance`` rad) that ``step`` (rad) would
    push further out."""
    return ((step < 0) & (q <= q_low + tolerance)) | ((step > 0) & (q >= q_high - tolerance))


def step_within_limits(
    law: Law,
    jacobian: np.ndarray,
    error: np.ndarray,
    q: np.ndarray,
    q_low: np.ndarray,
    q_high: np.ndarray,
    tolerance: float = 1e-4,
) -> np.ndarray:
    """``law(J, e)`` (a joint step, rad) with joints blocked at a limit (within
    ``tolerance`` rad) left out; those joints get a zero step."""
    if not (np.any(q <= q_low + tolerance) or np.any(q >= q_high - tolerance)):
        return law(jacobian, error)
    blocked = np.zeros(len(q), dtype=bool)
    while True:
        masked = np.where(blocked[None, :], 0.0, jacobian)
        step = law(masked, error)
        step[blocked] = 0.0
        pushed = pushing_out(step, q, q_low, q_high, tolerance)
        if not np.any(pushed & ~blocked):
            return step
        blocked |= pushed
