"""Which feature rows an observation measured: the env's visibility mask says which
points are current; the others hold a stale value (``on_lost="continue"``)."""

from __future__ import annotations

import numpy as np


def visible_rows(obs: dict[str, np.ndarray], n_joints: int) -> np.ndarray | None:
    """Mask (2k,) of the feature rows measured in ``obs`` (x and y of each visible
    point, from the observation's visibility part), or None when every point is."""
    n_features = obs["achieved_goal"].shape[0]
    mask = np.asarray(obs["observation"][n_features + n_joints :])
    if mask.min() > 0.5:
        return None
    return np.repeat(mask > 0.5, 2)


def common_rows(first: np.ndarray | None, second: np.ndarray | None) -> np.ndarray | None:
    """Rows measured in both of two observations (None: all rows, as above)."""
    if first is None:
        return second
    if second is None:
        return first
    return first & second


class HiddenFeatures:
    """Estimates (px) of the features a controller cannot see this step: a hidden row
    moves on from its last value by its row of J (px/rad, the controller's Jacobian at
    the previous step) times each joint displacement (rad), as the Kalman filter of
    ``pkm`` predicts it."""

    def __init__(self) -> None:
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None = None

    def start(self) -> None:
        """Forget the last step (a new episode)."""
        self._last = None

    def features(
        self, s: np.ndarray, q: np.ndarray, rows: np.ndarray | None, jacobian: np.ndarray | None
    ) -> np.ndarray:
        """``s`` (2k,) px with the rows not in ``rows`` replaced by their estimates (as
        it is when every row was measured); call once per step, ``jacobian`` (2k, n) the
        one the step about to be taken uses."""
        estimate = s
        if rows is not None and self._last is not None and self._last[2] is not None:
            last_s, last_q, last_jacobian = self._last
            estimate = np.where(rows, s, last_s + last_jacobian @ (q - last_q))
        self._last = (estimate, q, jacobian)
        return estimate
