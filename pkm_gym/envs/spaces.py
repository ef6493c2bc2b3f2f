"""The spaces of one pkm-gym env and the joint-angle normalisation of its observation."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from pkm_gym.envs.options import EnvOptions

#: Bound of ``error_observation``: asinh of an error larger than any image diagonal.
ERROR_BOUND = 10.0


def error_observation(achieved: np.ndarray, desired: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """asinh((desired - achieved) * scale), float32: the image error per coordinate with
    ``scale`` px per normalised unit, linear below 1 px and logarithmic above, so the
    last pixels are as visible to a network as the first hundred. Works on batches."""
    return np.arcsinh((np.asarray(desired) - np.asarray(achieved)) * scale).astype(np.float32)


def env_spaces(
    n_joints: int, n_points: int, options: EnvOptions | None = None
) -> tuple[spaces.Box, spaces.Dict]:
    """Action space (joint displacements in [-1, 1]) and the Dict observation space:
    ``observation`` (normalised features, joints, visibility), ``achieved_goal`` and
    ``desired_goal`` (normalised features); with ``options.image_obs`` also ``image``
    (``options.image_size``, W x H), with ``options.error_obs`` also ``error``
    (``error_observation``)."""
    n_features = 2 * n_points
    box = {
        "observation": spaces.Box(-1.0, 1.0, (n_features + n_joints + n_points,), np.float32),
        "achieved_goal": spaces.Box(-1.0, 1.0, (n_features,), np.float32),
        "desired_goal": spaces.Box(-1.0, 1.0, (n_features,), np.float32),
    }
    if options is not None and options.error_obs:
        box["error"] = spaces.Box(-ERROR_BOUND, ERROR_BOUND, (n_features,), np.float32)
    if options is not None and options.image_obs:
        width, height = options.image_size
        box["image"] = spaces.Box(0, 255, (height, width, 3), np.uint8)
    return spaces.Box(-1.0, 1.0, (n_joints,), np.float32), spaces.Dict(box)


def joint_normaliser(q_low: np.ndarray, q_high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(gain, offset) with ``q * gain - offset`` in [-1, 1] for q in [q_low, q_high], rad."""
    gain = 2.0 / np.maximum(q_high - q_low, 1e-12)
    return gain, q_low * gain + 1.0
