"""A compiled first pass of the task sampler's view test (numba, optional).

Task sampling rejects most candidates on their view alone (the wrist camera sees the
board from about 1 % of the arm's poses), and the numpy view test (``Sensor.view_q``:
the batched DH chain, the camera, the projection) costs a few microseconds per
candidate. ``possibly_viewable`` runs the same chain and projection per candidate in
one compiled loop and rules out only candidates that fail a test (image margin, depth,
camera height) by more than ``SLACK`` (px or m); the survivors then take the exact numpy
test, so the verdicts, and the tasks drawn, are the same with or without numba (both
compute in float64 to about 1e-12 px here, far inside the slack).

Without numba installed (``pip install pkm-gym[fast]``) ``possibly_viewable`` returns
None and every candidate takes the numpy test.
"""

from __future__ import annotations

import math

import numpy as np

from pkm_gym.registry import EYE_TO_HAND
from pkm_gym.sensor import Sensor

SLACK = 1e-6  # px, m: how far past a bound a candidate is still passed to numpy

try:
    import numba
except ImportError:  # the fast extra is not installed
    numba = None


def _kernel(q, dh, base, cam_in_hand, fixed, points, in_hand, bounds, out):  # pragma: no cover
    """``out[m]``: candidate ``q[m]`` (rad) within every bound, loosened by SLACK.
    ``dh`` rows (a, cos alpha, sin alpha, d); ``fixed`` the fixed camera [R | t] (3, 4)
    or the wrist camera's pose in the hand ``cam_in_hand``; ``bounds`` (focal, cx, cy,
    low_u, high_u, low_v, high_v, min_depth, max_depth, min_height)."""
    hand, link = np.empty((4, 4)), np.empty((4, 4))
    rot, centre, world = np.empty((3, 3)), np.empty(3), np.empty(3)
    focal, cx, cy, low_u, high_u, low_v, high_v, near, far, floor = bounds
    wrist = fixed.shape[0] == 0
    for m in range(q.shape[0]):
        hand[:] = base
        for i in range(dh.shape[0]):
            a, ca, sa, d = dh[i, 0], dh[i, 1], dh[i, 2], dh[i, 3]
            cb, sb = math.cos(q[m, i]), math.sin(q[m, i])
            link[0, 0], link[0, 1], link[0, 2], link[0, 3] = cb, -ca * sb, sa * sb, a * cb
            link[1, 0], link[1, 1], link[1, 2], link[1, 3] = sb, ca * cb, -sa * cb, a * sb
            link[2, 0], link[2, 1], link[2, 2], link[2, 3] = 0.0, sa, ca, d
            for r in range(3):
                h0, h1, h2, h3 = hand[r, 0], hand[r, 1], hand[r, 2], hand[r, 3]
                for c in range(4):
                    hand[r, c] = h0 * link[0, c] + h1 * link[1, c] + h2 * link[2, c]
                hand[r, 3] += h3
        ok = True
        if wrist:
            # camera rotation R = hand_R @ cam_R, centre = hand_R @ cam_t + hand_t
            for r in range(3):
                centre[r] = hand[r, 3]
                for c in range(3):
                    rot[r, c] = 0.0
                    for j in range(3):
                        rot[r, c] += hand[r, j] * cam_in_hand[j, c]
                    centre[r] += hand[r, c] * cam_in_hand[c, 3]
            ok = centre[2] >= floor - SLACK
        for p in range(points.shape[0]):
            if not ok:
                break
            for r in range(3):
                if in_hand:
                    world[r] = hand[r, 3]
                    for j in range(3):
                        world[r] += hand[r, j] * points[p, j]
                else:
                    world[r] = points[p, r]
            if wrist:
                x = y = z = 0.0
                for j in range(3):
                    offset = world[j] - centre[j]
                    x += offset * rot[j, 0]
                    y += offset * rot[j, 1]
                    z += offset * rot[j, 2]
            else:
                x, y, z = fixed[0, 3], fixed[1, 3], fixed[2, 3]
                for j in range(3):
                    x += fixed[0, j] * world[j]
                    y += fixed[1, j] * world[j]
                    z += fixed[2, j] * world[j]
            if z < near - SLACK or z > far + SLACK:
                ok = False
                break
            u, v = focal * x / z + cx, focal * y / z + cy
            ok = low_u - SLACK <= u <= high_u + SLACK and low_v - SLACK <= v <= high_v + SLACK
        out[m] = ok


_compiled = numba.njit(cache=True, nogil=True)(_kernel) if numba is not None else None


def possibly_viewable(
    sensor: Sensor,
    candidates: np.ndarray,
    margin_px: float,
    min_depth: float,
    max_depth: float,
    min_camera_height: float,
) -> np.ndarray | None:
    """Mask (M,) of the candidates (M, joints; rad) not ruled out by the compiled pass
    (the module doc), or None without numba. The fixed camera must have been fixed."""
    if _compiled is None:
        return None
    chain = sensor.chain_arrays()
    width, height = sensor.image_corner
    if sensor.view == EYE_TO_HAND:
        camera = sensor.fixed_camera
        if (-camera.rotation.T @ camera.translation)[2] < min_camera_height - SLACK:
            return np.zeros(len(candidates), dtype=bool)
    bounds = np.array(
        [
            sensor.focal,
            *sensor.principal_point,
            margin_px,
            width - margin_px,
            margin_px,
            height - margin_px,
            min_depth,
            max_depth,
            min_camera_height,
        ]
    )
    out = np.empty(len(candidates), dtype=bool)
    _compiled(
        np.ascontiguousarray(candidates, dtype=float),
        chain.dh,
        chain.base,
        chain.cam_in_hand,
        chain.fixed,
        chain.points,
        chain.in_hand,
        bounds,
        out,
    )
    return out
