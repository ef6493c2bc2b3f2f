"""Joint steps that reduce the image error e = s_f - s on a linear model ds = J dq
(J in px/rad, e in px, steps in rad), and the arm/wrist split of section 3.2.1."""

from __future__ import annotations

from functools import partial

import numpy as np


def gradient_step(jacobian: np.ndarray, error: np.ndarray, gain: float = 1.0) -> np.ndarray:
    """The report's law dq = gamma u, u the unit vector along J^T e (minus the gradient of
    the cost |e|^2 / 2). gamma = gain * (e . J u) / |J u|^2, the exact line minimum of the
    linear model along u, so the steps shrink as the error does and reach sub-pixel error
    (a fixed gamma would oscillate about the goal at its own length)."""
    direction = jacobian.T @ error
    norm = np.linalg.norm(direction)
    if norm == 0.0:
        return np.zeros(jacobian.shape[1])
    u = direction / norm
    change = jacobian @ u
    return gain * float(error @ change) / max(float(change @ change), 1e-300) * u


def gauss_newton_step(
    jacobian: np.ndarray, error: np.ndarray, gain: float = 1.0, damping: float = 0.0
) -> np.ndarray:
    """Least-squares step dq = gain (J^T J + damping^2 I)^-1 J^T e (damping in px/rad;
    0 gives the minimum-norm pseudo-inverse step)."""
    if damping == 0.0:
        step, *_ = np.linalg.lstsq(jacobian, error, rcond=None)
        return gain * step
    normal = jacobian.T @ jacobian
    normal.flat[:: normal.shape[0] + 1] += damping * damping
    return gain * np.linalg.solve(normal, jacobian.T @ error)


def centring_operator(n_points: int) -> np.ndarray:
    """(2k, 2k) matrix M with M s = the points of s minus their centroid, for s = [x1, y1,
    x2, y2, ...]: the image shape, blind to where the hand is."""
    mean = np.kron(np.full((n_points, n_points), 1.0 / n_points), np.eye(2))
    return np.eye(2 * n_points) - mean


def parallelness(features: np.ndarray, goal: np.ndarray) -> float:
    """The measure P of section 3.2.1 for marker points, px: RMS over the points of the
    difference between the centred current and goal point sets. Zero when the hand's
    image orientation (and apparent size) matches the goal's, growing with the rotation
    between them; it is blind to translation."""
    k = len(features) // 2
    m = centring_operator(k)
    return float(np.sqrt(np.sum((m @ (goal - features)) ** 2) / k))


def split_step(
    jacobian: np.ndarray,
    error: np.ndarray,
    law,
    arm: slice = slice(0, 3),
    wrist: slice = slice(3, 6),
) -> np.ndarray:
    """Arm/wrist split (section 3.2.1): the arm joints take ``law``'s step on the full
    cost; then the wrist joints take ``law``'s step on the parallelness of the features
    predicted after the arm move, s_a = s + J_a dq_a."""
    dq = np.zeros(jacobian.shape[1])
    dq[arm] = law(jacobian[:, arm], error)
    remaining = error - jacobian[:, arm] @ dq[arm]
    centre = centring_operator(len(error) // 2)
    dq[wrist] = law(centre @ jacobian[:, wrist], centre @ remaining)
    return dq


def boxed_step(law, jacobian: np.ndarray, error: np.ndarray, bound: float) -> np.ndarray:
    """``law(J, e)`` (a joint step, rad) solved within the box |dq_i| <= ``bound`` (rad,
    the action bound) rather than scaled down into it. While some joint exceeds the
    bound, the one that exceeds it most is fixed at +-``bound`` and ``law`` is solved
    again for the others on the error that the fixed joints leave (a greedy active set).
    A step already inside the box is returned as it is. Scaling keeps the direction,
    so the joint with the largest step sets the pace of all the others; here each
    joint left free takes the step that best uses the remaining room, so a step at the
    bound removes more of the error."""
    n = jacobian.shape[1]
    free = np.ones(n, dtype=bool)
    step = np.zeros(n)
    while True:
        trial = step.copy()
        if free.any():
            rest = error - jacobian[:, ~free] @ step[~free]
            trial[free] = law(jacobian[:, free], rest)
        over = np.where(free, np.abs(trial), 0.0)
        worst = int(np.argmax(over))
        if over[worst] <= bound * (1.0 + 1e-9) or not np.isfinite(over[worst]):
            return trial
        step[worst] = np.sign(trial[worst]) * bound
        free[worst] = False


def boxed_gauss_newton_step(
    jacobian: np.ndarray, error: np.ndarray, bound: float, gain: float = 1.0, damping: float = 0.0
) -> np.ndarray:
    """``boxed_step`` of the damped Gauss-Newton law, the same greedy active set, each
    joint fixed by an update of one inverse instead of a new solve: with P the inverse
    of the free joints' block of J^T J + damping^2 I (px^2/rad^2) and y their minimiser,
    fixing joint w at b gives y_F - P_Fw (y_w - b) / P_ww for the others and
    P_FF - P_Fw P_wF / P_ww for their inverse. Equal to
    ``boxed_step(partial(gauss_newton_step, ...))`` to rounding, in a fraction of its
    time; ``damping=0`` (a possibly singular J^T J) takes that path itself."""
    if damping <= 0.0 or not np.all(np.isfinite(jacobian)) or not np.all(np.isfinite(error)):
        law = partial(gauss_newton_step, gain=gain, damping=damping)
        return boxed_step(law, jacobian, error, bound)
    normal = jacobian.T @ jacobian
    normal.flat[:: normal.shape[0] + 1] += damping * damping
    inverse = np.linalg.inv(normal)
    minimiser = inverse @ (jacobian.T @ error)  # y, rad (before the gain)
    free = np.ones(normal.shape[0], dtype=bool)
    limit = bound * (1.0 + 1e-9)
    while True:
        trial = gain * minimiser
        over = np.where(free, np.abs(trial), 0.0)
        worst = int(np.argmax(over))
        if over[worst] <= limit or not np.isfinite(over[worst]):
            trial[~free] = minimiser[~free]  # the fixed joints hold their +-bound
            return trial
        fixed_at = np.sign(trial[worst]) * bound
        column = inverse[:, worst].copy()
        minimiser -= column * ((minimiser[worst] - fixed_at) / column[worst])
        inverse -= np.outer(column, column) / column[worst]
        inverse[worst, :] = inverse[:, worst] = 0.0  # exactly: the fixed joint stays put
        minimiser[worst] = fixed_at
        free[worst] = False
        if not free.any():
            return minimiser
