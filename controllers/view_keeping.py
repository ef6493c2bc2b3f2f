"""How far image points are from leaving the image."""

from __future__ import annotations

import numpy as np


def border_distance(features: np.ndarray, image_size: tuple[int, int]) -> np.ndarray:
    """Per point [x, y] (px): distance to the nearest image border, negative outside."""
    points = np.asarray(features, dtype=float).reshape(-1, 2)
    return np.minimum(points, np.asarray(image_size, dtype=float) - points).min(axis=1)
