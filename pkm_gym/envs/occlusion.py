"""Image features with some markers undetected (hidden behind the arm, say), for
``on_lost="continue"``: the detected ones are current, the others keep their last
value, and the episode goes on until one stays lost too long or leaves the image."""

from __future__ import annotations

import numpy as np

from pkm_gym.features import Detection
from pkm_gym.sensor import Sensor


def partial_features(
    sensor: Sensor,
    detection: Detection,
    projected: np.ndarray,
    previous: np.ndarray | None,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, str | None]:
    """Pixel features (2k,), visibility (k,) and a failure or None from a detection
    that missed some markers. Detected markers: their centroids plus the sensor's noise.
    Undetected ones: their ``previous`` value (k, 2; px), or, in an episode's first
    frame (``previous`` None), their projection ``projected`` (k, 2; px). The failure
    is "left_image" when a detected centroid, or the projection of an undetected marker,
    lies outside the image: a marker that left the view is not coming back."""
    visible = detection.visible
    noisy = sensor.add_noise(np.where(visible[:, None], detection.centroids, 0.0), rng)
    last = projected if previous is None else previous
    pixels = np.where(visible[:, None], noisy, last)
    corner = sensor.image_corner
    judged = np.where(visible[:, None], pixels, projected)
    inside = ((judged >= 0.0) & (judged <= corner)).all(axis=1)
    return pixels.ravel(), visible, None if inside.all() else "left_image"


class LostCounter:
    """Consecutive steps each of k points has gone undetected; ``update`` says when one
    has been lost for more than ``limit`` steps."""

    def __init__(self, n_points: int, limit: int) -> None:
        self.steps = np.zeros(n_points, dtype=int)
        self.limit = int(limit)

    def reset(self) -> None:
        self.steps[:] = 0

    @property
    def any_lost(self) -> bool:
        """True when some point was undetected at the last update."""
        return bool(self.steps.any())

    def update(self, visible: np.ndarray) -> bool:
        """Count a frame with visibility ``visible`` (k,); True once a point has been
        undetected in more than ``limit`` consecutive frames."""
        self.steps = np.where(visible, 0, self.steps + 1)
        return bool((self.steps > self.limit).any())
