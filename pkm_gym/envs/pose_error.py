"""How far the hand, or the camera it carries, is from its goal pose."""

from __future__ import annotations

import mujoco
import numpy as np

#: The site at the hand's frame (the last link's origin, which carries the markers).
HAND_SITE = "ee"


def pose_error(data: mujoco.MjData, goal: mujoco.MjData, camera: int | None = None) -> np.ndarray:
    """[position error, m; rotation angle, rad] between the current and the goal pose
    of the hand's frame (site ``HAND_SITE``) or, given ``camera``'s id, of that camera's
    frame (eye-in-hand: the wrist camera, whose pose the landmarks' image fixes).
    ``data`` and ``goal`` hold one model after ``mj_kinematics`` and ``mj_camlight``."""
    now, target = (
        (data.site(HAND_SITE), goal.site(HAND_SITE))
        if camera is None
        else (data.cam(camera), goal.cam(camera))
    )
    relative = now.xmat.reshape(3, 3).T @ target.xmat.reshape(3, 3)
    sine = np.linalg.norm(relative.T[np.triu_indices(3, 1)] - relative[np.triu_indices(3, 1)])
    angle = np.arctan2(sine, np.trace(relative) - 1.0)  # both sides scaled by 2
    return np.array([np.linalg.norm(now.xpos - target.xpos), angle])
