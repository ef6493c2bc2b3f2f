"""How far the hand is from its goal pose."""

from __future__ import annotations

import mujoco
import numpy as np


def pose_error(data: mujoco.MjData, goal: mujoco.MjData) -> np.ndarray:
    """Hand pose error (position m, rotation angle rad) between current and goal."""
    cos_angle = np.clip(
        (np.trace(data.xmat[-1].reshape(3, 3).T @ goal.xmat[-1].reshape(3, 3)) - 1.0) / 2.0,
        -1.0,
        1.0,
    )
    return np.array([np.linalg.norm(data.xpos[-1] - goal.xpos[-1]), np.arccos(cos_angle)])
