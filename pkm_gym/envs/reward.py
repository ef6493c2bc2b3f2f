"""The goal-conditioned reward: RMS point error between feature sets, dense, sparse or
logarithmic."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

LOG_101 = float(np.log(101.0))  # the log reward is -1 at 100 px


def pixel_scale(image_size: tuple[int, int], n_points: int) -> np.ndarray:
    """Pixels per normalised unit for each of the 2k features: half the image width for
    x, half its height for y."""
    width, height = image_size
    return np.tile([width / 2.0, height / 2.0], n_points)


def normalise_pixels(pixels: np.ndarray, inverse_scale: np.ndarray) -> np.ndarray:
    """Pixel features (..., 2k) mapped to [-1, 1] by the image size (clipped);
    ``inverse_scale`` is ``1 / pixel_scale``."""
    return np.minimum(np.maximum(pixels * inverse_scale - 1.0, -1.0), 1.0)


class FeatureReward:
    """Rewards from normalised features (pixels mapped to [-1, 1] by the image size).

    Dense: minus the RMS point error in units of the image half-diagonal. Sparse: -1
    while the RMS point error exceeds ``success_px``, else 0. Log: -log(1 + RMS px) /
    log(101), -1 at 100 px, and as steep from 1 px to 0 as from 100 px to 20 px, so the
    last pixels pay. Works on batches (the last axis holds the 2k features)."""

    def __init__(self, kind: str, image_size: tuple[int, int], n_points: int, success_px: float):
        width, height = image_size
        self.kind = kind
        self._image_size = (width, height)
        self.n_points = n_points
        self.success_px = success_px
        self.scale = pixel_scale(image_size, n_points)  # px per normalised unit
        self.inverse_scale = 1.0 / self.scale
        self._per_px = 1.0 / (np.hypot(width, height) / 2.0)

    @property
    def floor(self) -> float:
        """The reward of an RMS error of one image diagonal: the farthest normalised
        (clipped to the image) features can be from a goal in the image, so no step in
        view is rewarded less."""
        return self.from_rms_one(float(np.hypot(*self._image_size)))

    def failure_reward(self, option: float | None, horizon: int) -> float:
        """What a step that ends its episode in a failure earns on top of its reward:
        ``option``, or for None ``horizon`` steps at ``floor``, so that an episode of at
        most ``horizon`` steps never earns more by failing than by staying in view (the
        envs pass the registered step limit, 200, whatever limit an env runs under)."""
        return float(option) if option is not None else horizon * self.floor

    @property
    def per_px(self) -> float:
        """Dense reward lost per px of RMS point error: 1 / the image half-diagonal."""
        return self._per_px

    def normalise(self, pixels: np.ndarray) -> np.ndarray:
        """Pixel features (..., 2k) mapped to [-1, 1] by the image size (clipped)."""
        return normalise_pixels(pixels, self.inverse_scale)

    def rms_px(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """RMS over the points of the pixel distance between normalised feature sets."""
        diff = (np.asarray(achieved) - np.asarray(desired)) * self.scale
        if diff.ndim == 1:
            return np.sqrt(diff @ diff / self.n_points)
        return np.sqrt((diff * diff).sum(axis=-1) / self.n_points)

    def rms_px_one(self, achieved: np.ndarray, desired: np.ndarray) -> float:
        """``rms_px`` of one pair of feature sets (2k,), px, as a Python float."""
        diff = (achieved - desired) * self.scale
        return math.sqrt(float(diff @ diff) / self.n_points)

    def from_rms_one(self, rms_px: float) -> float:
        """``from_rms`` of one RMS point error (px) as a Python float, the same number
        (dense and sparse on Python floats: one rounding to float32 as there)."""
        if self.kind == "dense":
            return -float(np.float32(rms_px * self._per_px))
        if self.kind == "sparse":
            return -1.0 if rms_px > self.success_px else -0.0
        return float(self.from_rms(np.float64(rms_px)))

    def from_rms(self, rms_px: np.ndarray) -> np.ndarray:
        """Reward (float32) for an RMS point error in px."""
        if self.kind == "sparse":
            return -(rms_px > self.success_px).astype(np.float32)
        if self.kind == "log":
            return -(np.log1p(rms_px) / LOG_101).astype(np.float32)
        return -(rms_px * self._per_px).astype(np.float32)

    def __call__(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """Reward (float32) for normalised achieved and desired features."""
        return self.from_rms(self.rms_px(achieved, desired))


def failed_transitions(info: Any, size: int) -> np.ndarray:
    """(size,) bool: which transitions of ``info`` ended in a failure (its "failure" is
    not None). ``info``: None, one info dict (a single env's, or a vector env's with one
    entry per arm), or one info dict per transition (HER's batches)."""
    if info is None:
        return np.zeros(size, dtype=bool)
    if isinstance(info, dict):
        failure = info.get("failure")
        if isinstance(failure, np.ndarray):
            return np.array([value is not None for value in failure.ravel()], dtype=bool)
        return np.full(size, failure is not None)
    items = np.ravel(info)
    return np.fromiter((item.get("failure") is not None for item in items), bool, len(items))


def charge_failures(reward: np.ndarray, info: Any, charge: float) -> np.ndarray:
    """``reward`` (``compute_reward``'s batch) plus ``charge`` where ``info`` says the
    transition ended in a failure (``failed_transitions``), in ``reward``'s dtype; the
    info is not read when the charge is 0."""
    if charge == 0.0:
        return reward
    failed = failed_transitions(info, reward.size)
    if not failed.any():
        return reward
    return (reward + np.where(failed.reshape(reward.shape), charge, 0.0)).astype(reward.dtype)
