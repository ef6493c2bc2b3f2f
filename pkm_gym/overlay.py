"""Drawing on rendered frames: the translucent goal ghost and feature overlays."""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

from pkm_gym.registry import MARKERS

# The arm at the goal: translucent light blue, lit from within, so that it reads against
# the gray floor and beside the light arm at normal video size.
GHOST_RGBA = (0.35, 0.7, 1.0, 0.45)
GHOST_EMISSION = 0.35
#: The ghost's surfaces lie this far outside the arm's, m: where a link is at its goal
#: (or only turned about its own axis, as the base cylinder is by joint 1) the two would
#: otherwise share a depth and z-fight in stripes. 1 mm is about 40 times the depth
#: buffer's resolution 2 m from the camera (24 bits, znear 0.01 m) and well under a
#: pixel in a video frame.
GHOST_SHELL_M = 1e-3
#: The shapes whose size is a set of half-extents that the shell can grow.
SOLIDS = (
    mujoco.mjtGeom.mjGEOM_SPHERE,
    mujoco.mjtGeom.mjGEOM_CAPSULE,
    mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    mujoco.mjtGeom.mjGEOM_CYLINDER,
    mujoco.mjtGeom.mjGEOM_BOX,
)


def add_ghost(
    model: mujoco.MjModel,
    goal_data: mujoco.MjData,
    option: mujoco.MjvOption,
    scene: mujoco.MjvScene,
) -> None:
    """Add the arm at ``goal_data``'s pose to ``scene`` as a translucent blue ghost (the
    gray hand of the report's Figure 3.3, in a colour that stands out from the floor),
    each primitive grown by ``GHOST_SHELL_M`` so that it never shares a surface with the
    arm; static scenery is not duplicated."""
    first = scene.ngeom
    mujoco.mjv_addGeoms(
        model, goal_data, option, mujoco.MjvPerturb(), mujoco.mjtCatBit.mjCAT_DYNAMIC, scene
    )
    for i in range(first, scene.ngeom):
        geom = scene.geoms[i]
        geom.rgba[:] = GHOST_RGBA
        geom.emission = GHOST_EMISSION
        if geom.type in SOLIDS:
            geom.size[:] += GHOST_SHELL_M


def draw_features(
    frame: np.ndarray, current_px: np.ndarray, goal_px: np.ndarray, label: bool = True
) -> np.ndarray:
    """A copy of ``frame`` (RGB uint8) with current features as circles, goal features as
    crosses, a line from each to its goal, and (``label``) the RMS error in px."""
    canvas = np.ascontiguousarray(frame).copy()
    colours = [marker.draw_rgb for marker in MARKERS]
    for i, (now, goal) in enumerate(zip(current_px, goal_px, strict=True)):
        colour = colours[i % len(colours)]
        a = tuple(int(round(v)) for v in now - 0.5)
        b = tuple(int(round(v)) for v in goal - 0.5)
        cv2.line(canvas, a, b, (255, 255, 255), 1, cv2.LINE_AA)
        cv2.circle(canvas, a, 7, colour, 1, cv2.LINE_AA)
        cv2.drawMarker(canvas, b, colour, cv2.MARKER_CROSS, 12, 1)
    if not label:
        return canvas
    rms = float(np.sqrt(np.mean(np.sum((current_px - goal_px) ** 2, axis=1))))
    cv2.putText(
        canvas,
        f"RMS error {rms:.2f} px",
        (8, 18),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        (255, 255, 255),
        1,
        cv2.LINE_AA,
    )
    return canvas
