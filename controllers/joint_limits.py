"""Steps that respect the joint range: a joint at a limit that the step would push
further out is taken out of the solve (its Jacobian column zeroed) and the step is
solved again for the others, instead of being scaled down behind a joint that cannot
move."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Law = Callable[[np.ndarray, np.ndarray], np.ndarray]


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
    at_low, at_high = q <= q_low + tolerance, q >= q_high - tolerance
    if not (at_low.any() or at_high.any()):
        return law(jacobian, error)
    blocked = np.zeros(len(q), dtype=bool)
    while True:
        masked = np.where(blocked[None, :], 0.0, jacobian)
        step = law(masked, error)
        step[blocked] = 0.0
        pushing_out = ((step < 0) & at_low) | ((step > 0) & at_high)
        if not np.any(pushing_out & ~blocked):
            return step
        blocked |= pushing_out
