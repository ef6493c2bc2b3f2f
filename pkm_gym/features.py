"""Image features: marker centroids detected in a rendered frame (OpenCV). The same points
predicted from the model come from ``pkm_gym.sensor``.

Pixels follow ``pkm_gym.camera``: x right, y down, origin at the top-left pixel corner.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pkm_gym.registry import MARKER_COLOURS, marker

# A marker pixel: hue within HUE_TOLERANCE of its marker's (OpenCV 0..180), saturation
# and value both high.
HUE_TOLERANCE = 12
MIN_SATURATION = 160
MIN_VALUE = 90
# Tracking window: the previous centroids' bounding box widened by this much, px (more
# than a marker moves in one step at the default action bound).
TRACK_MARGIN_PX = 80


@dataclass(frozen=True)
class Detection:
    """Detected markers: centroids (k, 2) in px (NaN where not visible), the visibility
    mask (k,) and each blob's area in px."""

    centroids: np.ndarray
    visible: np.ndarray
    areas: np.ndarray


def colour_mask(image_rgb: np.ndarray, colour: str) -> np.ndarray:
    """Binary mask (H, W) of the pixels of a marker colour in an RGB uint8 image."""
    return _mask_from_hsv(cv2.cvtColor(np.ascontiguousarray(image_rgb), cv2.COLOR_RGB2HSV), colour)


def _mask_from_hsv(hsv: np.ndarray, colour: str) -> np.ndarray:
    hue = hsv[..., 0].astype(np.int16)
    distance = np.abs(hue - marker(colour).hue)
    distance = np.minimum(distance, 180 - distance)
    return (
        (distance <= HUE_TOLERANCE) & (hsv[..., 1] >= MIN_SATURATION) & (hsv[..., 2] >= MIN_VALUE)
    ).astype(np.uint8)


def detect_markers(
    image_rgb: np.ndarray,
    colours: tuple[str, ...] = MARKER_COLOURS,
    min_area: int = 4,
) -> Detection:
    """Find one marker of each colour in ``colours``: the largest connected blob of that
    colour, its centroid from image moments. A colour with no blob of at least
    ``min_area`` px is reported not visible (NaN centroid)."""
    image_rgb = np.asarray(image_rgb)
    if image_rgb.ndim != 3 or image_rgb.shape[2] != 3 or image_rgb.dtype != np.uint8:
        raise ValueError(
            f"need an RGB uint8 image (H, W, 3), got {image_rgb.dtype} {image_rgb.shape}"
        )
    detection, _ = _detect(image_rgb, colours, min_area)
    return detection


def _detect(
    image_rgb: np.ndarray, colours: tuple[str, ...], min_area: int
) -> tuple[Detection, np.ndarray]:
    """The detection and each blob's bounding box (k, 4: x, y, w, h px; zeros where not
    found)."""
    centroids = np.full((len(colours), 2), np.nan)
    areas = np.zeros(len(colours), dtype=int)
    boxes = np.zeros((len(colours), 4), dtype=int)
    hsv = cv2.cvtColor(np.ascontiguousarray(image_rgb), cv2.COLOR_RGB2HSV)
    for i, colour in enumerate(colours):
        mask = _mask_from_hsv(hsv, colour)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if count < 2:
            continue
        largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        area = int(stats[largest, cv2.CC_STAT_AREA])
        if area < min_area:
            continue
        moments = cv2.moments((labels == largest).astype(np.uint8), binaryImage=True)
        # Moments count pixel indices; pixel centres sit half a pixel further on.
        centroids[i] = (
            moments["m10"] / moments["m00"] + 0.5,
            moments["m01"] / moments["m00"] + 0.5,
        )
        areas[i] = area
        boxes[i] = stats[largest, :4]
    return Detection(centroids, ~np.isnan(centroids[:, 0]), areas), boxes


def track_markers(
    image_rgb: np.ndarray,
    previous: np.ndarray,
    colours: tuple[str, ...] = MARKER_COLOURS,
    margin_px: int = TRACK_MARGIN_PX,
    min_area: int = 4,
) -> Detection:
    """``detect_markers`` in the window around the ``previous`` centroids (k, 2; px)
    widened by ``margin_px``, as a tracker searches; the whole frame when a marker is
    missing there or its blob touches the window's edge (it may be cut)."""
    height, width = image_rgb.shape[:2]
    if not np.all(np.isfinite(previous)):
        return detect_markers(image_rgb, colours, min_area)
    x0, y0 = np.maximum(np.floor(previous.min(axis=0) - margin_px).astype(int), 0)
    x1 = min(int(np.ceil(previous[:, 0].max() + margin_px)), width)
    y1 = min(int(np.ceil(previous[:, 1].max() + margin_px)), height)
    if x1 - x0 < 2 or y1 - y0 < 2:
        return detect_markers(image_rgb, colours, min_area)
    detection, boxes = _detect(image_rgb[y0:y1, x0:x1], colours, min_area)
    left, top = boxes[:, 0], boxes[:, 1]
    right, bottom = left + boxes[:, 2], top + boxes[:, 3]
    cut = (
        ((left == 0) & (x0 > 0))
        | ((top == 0) & (y0 > 0))
        | ((right == x1 - x0) & (x1 < width))
        | ((bottom == y1 - y0) & (y1 < height))
    )
    if not detection.visible.all() or cut.any():
        return detect_markers(image_rgb, colours, min_area)
    return Detection(detection.centroids + (x0, y0), detection.visible, detection.areas)
