"""The one translation between a pkm-gym env's ``(obs, info)`` and a ``Measurement``,
both ways: controllers act on measurements, learned policies on observations."""

from __future__ import annotations

from typing import Any

import numpy as np

from pkm_gym.envs.reward import normalise_pixels, pixel_scale
from pkm_gym.envs.spaces import joint_normaliser
from pkm_gym.measurement import Measurement, ServoSpec

#: Prefix of the ``info`` entries only the simulator knows.
PRIVILEGED_PREFIX = "privileged_"


def measurement_from(
    spec: ServoSpec, obs: dict[str, np.ndarray], info: dict[str, Any]
) -> Measurement:
    """The measurement in an env's ``obs`` and ``info``: features and goal (px) from
    ``info``, joint angles (rad) decoded from the observation's encoder part (float32,
    as a policy sees them), visibility from its mask, the ``privileged_*`` entries."""
    n_features = spec.n_features
    observation = obs["observation"]
    if observation.shape != (n_features + spec.n_joints + spec.n_points,):
        raise ValueError(
            f"observation of shape {observation.shape} is not one of this spec's "
            f"({spec.n_points} points, {spec.n_joints} joints)"
        )
    q_norm = np.asarray(observation[n_features : n_features + spec.n_joints], float)
    q = spec.q_low + (q_norm + 1.0) * (spec.q_high - spec.q_low) / 2.0
    privileged = {key: value for key, value in info.items() if key.startswith(PRIVILEGED_PREFIX)}
    features = np.array(info["features_px"], dtype=float).reshape(n_features)  # copies:
    goal = np.array(info["goal_px"], dtype=float).reshape(n_features)  # the info may change
    visible = observation[n_features + spec.n_joints :] > 0.5
    return Measurement.unchecked(features, goal, visible, q, privileged, obs.get("image"))


def observation_from(spec: ServoSpec, measurement: Measurement) -> dict[str, np.ndarray]:
    """The observation a pkm-gym env with ``spec`` would give for ``measurement`` (the
    ``observation``, ``achieved_goal`` and ``desired_goal`` entries, float32, and
    ``image`` where the measurement has one); the same bits as the env's for a
    measurement that ``measurement_from`` decoded."""
    measurement.check(spec)
    inverse_scale = 1.0 / pixel_scale(spec.image_size, spec.n_points)
    achieved = normalise_pixels(measurement.features_px, inverse_scale)
    desired = normalise_pixels(measurement.goal_px, inverse_scale)
    gain, offset = joint_normaliser(spec.q_low, spec.q_high)
    q_norm = measurement.q * gain - offset
    visible = measurement.visible.astype(float)
    obs = {
        "observation": np.concatenate([achieved, q_norm, visible], dtype=np.float32),
        "achieved_goal": achieved.astype(np.float32),
        "desired_goal": desired.astype(np.float32),
    }
    if measurement.image is not None:
        obs["image"] = measurement.image
    return obs
