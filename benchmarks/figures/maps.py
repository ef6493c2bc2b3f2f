"""The perceptual kinematic map of an env sampled in joint space: where its task camera
sees the tracked points for given joint angles, on a private copy of the MuJoCo state."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np


@dataclass(frozen=True)
class View:
    """The tracked points at one configuration, world frame (m) and image (px)."""

    points_world: np.ndarray  # (k, 3), m
    pixels: np.ndarray  # (k, 2), px, x right, y down
    depths: np.ndarray  # (k,), m along the optical axis
    camera_centre: np.ndarray  # (3,), m
    joint_axes: np.ndarray  # (6, 3), unit axes of J1..J6 in the world frame


@dataclass(frozen=True)
class GridSample:
    """One tracked point over a (J1, J2) grid: arrays indexed [J1 index, J2 index]."""

    pixels: np.ndarray  # (n1, n2, 2), px
    points_world: np.ndarray  # (n1, n2, 3), m
    depths: np.ndarray  # (n1, n2), m


class PointMap:
    """The PKM of ``env`` (any wrapper of a pkm-gym env): the task camera's image of the
    env's tracked points (``point_names``) as a function of all six joint angles (rad)."""

    def __init__(self, env: gym.Env) -> None:
        base = env.unwrapped
        self.env = base
        self.model = base.model
        self.data = mujoco.MjData(self.model)
        self.site_ids = [self.model.site(name).id for name in base.point_names]

    def view(self, q: np.ndarray) -> View:
        """The tracked points seen at joint angles ``q`` (6,), rad."""
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        camera = self.env.sensor.camera_at(self.data)
        points = self.data.site_xpos[self.site_ids].copy()
        pixels, depths = self.env.sensor.project_reference(self.data)
        return View(
            points,
            pixels,
            depths,
            -camera.rotation.T @ camera.translation,
            self.data.xaxis[: self.model.njnt].copy(),
        )

    def grid(self, j1: np.ndarray, j2: np.ndarray) -> GridSample:
        """The first tracked point over the (J1, J2) grid (rad), other joints at the env's
        held values."""
        views = [[self.view(joint_pose(self.env, a, b)) for b in j2] for a in j1]
        return GridSample(
            np.array([[v.pixels[0] for v in row] for row in views]),
            np.array([[v.points_world[0] for v in row] for row in views]),
            np.array([[v.depths[0] for v in row] for row in views]),
        )


def joint_pose(env: gym.Env, j1: float, j2: float) -> np.ndarray:
    """All six joint angles (rad): J1, J2 given, J3..J6 at the env's held values."""
    q = np.array(env.unwrapped.held_q, dtype=float)
    q[:2] = j1, j2
    return q


def jacobian_determinants(env: gym.Env, j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """det J (px^2/rad^2) of the env's exact 2x2 feature Jacobian over the (J1, J2) grid
    (rad): array (len(j1), len(j2))."""
    base = env.unwrapped
    return np.array(
        [[np.linalg.det(base.feature_jacobian(joint_pose(base, a, b))) for b in j2] for a in j1]
    )


def roots_on_grid(
    function: Callable[[float], float], grid: np.ndarray, tolerance: float = 1e-12
) -> list[float]:
    """Roots of a continuous scalar ``function``: one per sign change between consecutive
    samples of ``grid``, refined by bisection to ``tolerance`` (grid units)."""
    values = [function(x) for x in grid]
    roots = []
    for low, high, f_low, f_high in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if f_low == 0.0:
            roots.append(float(low))
        elif f_low * f_high < 0.0:
            roots.append(_bisect(function, float(low), float(high), f_low, tolerance))
    return roots


def _bisect(
    function: Callable[[float], float], low: float, high: float, f_low: float, tolerance: float
) -> float:
    """A root of ``function`` in [low, high], where it changes sign (f_low = f(low))."""
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        f_middle = function(middle)
        if f_middle == 0.0:
            return middle
        if f_low * f_middle < 0.0:
            high = middle
        else:
            low, f_low = middle, f_middle
    return 0.5 * (low + high)


def crease_offset(view: View) -> float:
    """Distance (m) along the J2 axis from the camera centre to the first tracked point.
    J2 turns the point (eye-to-hand) or the camera (eye-in-hand) about that axis, which
    keeps this distance; where it is zero the point's circle lies in a plane through the
    camera centre and its image degenerates to a line segment: the report's crease."""
    return float(view.joint_axes[1] @ (view.points_world[0] - view.camera_centre))
