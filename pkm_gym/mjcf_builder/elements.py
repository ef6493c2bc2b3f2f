"""The pieces every part of the scene is built from: numbers rounded for the spec,
rotations as quaternions, and rods (capsules and cylinders between two points)."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.mjcf_builder.dimensions import GROUP_ARM

# Every number given to the spec is rounded to 1e-12 and to 12 significant digits, so
# that the files are stable across platforms (``files.XML_DIGITS``: how they are written).
DECIMALS = 12
SIGNIFICANT_DIGITS = 12


CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER
BOX = mujoco.mjtGeom.mjGEOM_BOX


def num(x: float) -> float:
    """``x`` rounded to 1e-12, then to 12 significant digits (and -0 made 0)."""
    return float(f"{round(float(x), DECIMALS) + 0.0:.{SIGNIFICANT_DIGITS}g}")


def vec(values: np.ndarray | tuple[float, ...]) -> list[float]:
    """``values`` rounded one by one (``num``), as a list."""
    return [num(v) for v in values]


def quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0."""
    m = rotation
    w = np.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    x = np.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0
    y = np.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0
    z = np.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0
    x = np.copysign(x, m[2, 1] - m[1, 2])
    y = np.copysign(y, m[0, 2] - m[2, 0])
    z = np.copysign(z, m[1, 0] - m[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def rod(
    body: mujoco.MjsBody,
    kind: mujoco.mjtGeom,
    start: np.ndarray | tuple[float, ...],
    end: np.ndarray | tuple[float, ...],
    radius: float,
    material: str,
    group: int = GROUP_ARM,
) -> None:
    """A capsule or cylinder of ``radius`` m from ``start`` to ``end`` (body frame, m)."""
    body.add_geom(
        type=kind,
        fromto=vec((*start, *end)),
        size=[num(radius), 0.0, 0.0],
        material=material,
        group=group,
    )
