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
