"""Feature rows a controller measured: a measurement's visibility says which points are
current; the others hold a stale value (``on_lost="continue"``); and how far image points
are from leaving the image."""

from __future__ import annotations

import numpy as np


def common_rows(first: np.ndarray | None, second: np.ndarray | None) -> np.ndarray | None:
    """Rows measured in both of two measurements (None: all rows, as
    ``Measurement.visible_rows``)."""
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


def border_distance(features: np.ndarray, image_size: tuple[int, int]) -> np.ndarray:
    """Per point [x, y] (px): distance to the nearest image border, negative outside."""
    points = np.asarray(features, dtype=float).reshape(-1, 2)
    return np.minimum(points, np.asarray(image_size, dtype=float) - points).min(axis=1)
