"""Denavit-Hartenberg kinematics of the PUMA 560 and the Kawasaki Js-10 (pure numpy).

Conventions follow the report (Cucka and Ohya 1994, section 2.1.1): standard DH, the
link transform ``A_{i-1,i}`` of that section, the joint variable ``q_i = beta_i`` for the
revolute joints. Frames ``0..n`` are the DH frames ``{O_i, X_i, Y_i, Z_i}``; every pose
returned here is expressed in the base frame 0, in metres and radians.
``Robot.base_in_world`` places frame 0 in the world (MuJoCo) frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEG = np.pi / 180.0
MM = 1e-3


@dataclass(frozen=True)
class DHLink:
    """One row of a DH table: ``a`` (the report's l_i) and ``d`` in m, ``alpha`` in rad,
    joint range ``[q_min, q_max]`` in rad. All joints are revolute with zero offset."""

    a: float
    alpha: float
    d: float
    q_min: float
    q_max: float


@dataclass(frozen=True)
class Robot:
    """A serial arm: its DH table, where frame 0 sits in the world, and provenance."""

    name: str
    title: str
    links: tuple[DHLink, ...]
    base_in_world: np.ndarray  # 4x4 homogeneous pose of DH frame 0 in the world frame
    source: str

    @property
    def n_joints(self) -> int:
        """Number of joints (6 for both arms)."""
        return len(self.links)

    @property
    def q_min(self) -> np.ndarray:
        """Lower joint limits, rad."""
        return np.array([link.q_min for link in self.links])

    @property
    def q_max(self) -> np.ndarray:
        """Upper joint limits, rad."""
        return np.array([link.q_max for link in self.links])


def _translation(z: float) -> np.ndarray:
    pose = np.eye(4)
    pose[2, 3] = z
    return pose


PUMA560 = Robot(
    name="puma560",
    title="Unimation PUMA 560",
    links=(
        # a, alpha, d: Fu, Gonzalez and Lee, "Robotics: Control, Sensing, Vision, and
        # Intelligence" (1987), PUMA 560 table, as the report's Table 2.1 lists it.
        # Joint ranges: the same book's PUMA 560 joint ranges (J1..J6).
        DHLink(a=0.0 * MM, alpha=-90 * DEG, d=0.0 * MM, q_min=-160 * DEG, q_max=160 * DEG),
        DHLink(a=431.8 * MM, alpha=0 * DEG, d=149.09 * MM, q_min=-225 * DEG, q_max=45 * DEG),
        DHLink(a=-20.32 * MM, alpha=90 * DEG, d=0.0 * MM, q_min=-45 * DEG, q_max=225 * DEG),
        DHLink(a=0.0 * MM, alpha=-90 * DEG, d=433.07 * MM, q_min=-110 * DEG, q_max=170 * DEG),
        DHLink(a=0.0 * MM, alpha=90 * DEG, d=0.0 * MM, q_min=-100 * DEG, q_max=100 * DEG),
        DHLink(a=0.0 * MM, alpha=0 * DEG, d=56.25 * MM, q_min=-266 * DEG, q_max=266 * DEG),
    ),
    # Shoulder (frame 0) height above the floor, 0.6718 m: the pedestal of Corke's
    # Puma560 model (Robotics Toolbox for Python, models/DH/Puma560.py).
    base_in_world=_translation(0.6718),
    source=(
        "DH table and joint ranges: Fu, Gonzalez and Lee (1987), as used by the report "
        "(Table 2.1). Shoulder height: Corke's Puma560 (Robotics Toolbox)."
    ),
)

JS10 = Robot(
    name="js10",
    title="Kawasaki Js-10",
    links=(
        # APPROXIMATE. Kawasaki publishes no DH table for the Js-10. a, alpha, d come from
        # the one table found, a university course's (EECS 489, Case Western Reserve
        # University, 2012). Its a1 = 100 mm and a2 = 650 mm match Kawasaki's later
        # 10 kg arms (RS010, FS10E).
        # Joint ranges: Kawasaki RS010 ranges (J1 +-160, J2 -105..140, J3 -155..120,
        # J4 +-270, J5 +-145, J6 +-360 deg), adapted to this table's zero pose:
        # - J2: Kawasaki's zero is the upper arm upright, here q2 = -90 deg, so
        #   q2 = J2 - 90 deg gives -195..50 deg.
        # - J3: this table's elbow has no lateral offset (the RS010's side-mounted
        #   forearm, which lets it fold past the upper arm, is not modelled), so the
        #   RS010's 275 deg span is centred on the stretched pose q3 = 90 deg, as the
        #   FGL PUMA range (-45..225) is: -47.5..227.5 deg.
        # - J1, J4, J5, J6: as the RS010 (zero is the straight wrist in both).
        DHLink(a=100.0 * MM, alpha=-90 * DEG, d=0.0 * MM, q_min=-160 * DEG, q_max=160 * DEG),
        DHLink(a=650.0 * MM, alpha=0 * DEG, d=0.0 * MM, q_min=-195 * DEG, q_max=50 * DEG),
        DHLink(a=0.0 * MM, alpha=90 * DEG, d=0.0 * MM, q_min=-47.5 * DEG, q_max=227.5 * DEG),
        DHLink(a=0.0 * MM, alpha=-90 * DEG, d=600.0 * MM, q_min=-270 * DEG, q_max=270 * DEG),
        DHLink(a=0.0 * MM, alpha=90 * DEG, d=0.0 * MM, q_min=-145 * DEG, q_max=145 * DEG),
        DHLink(a=0.0 * MM, alpha=0 * DEG, d=125.0 * MM, q_min=-360 * DEG, q_max=360 * DEG),
    ),
    # Shoulder height 0.43 m: a modelling choice (no published figure for the Js-10),
    # high enough that the arm clears the floor over most of the J2 range.
    base_in_world=_translation(0.43),
    source=(
        "APPROXIMATE: DH table from a course (EECS 489, Case Western, 2012), joint ranges "
        "adapted from the Kawasaki RS010; shoulder height chosen. No manufacturer table "
        "for the Js-10 is published."
    ),
)

ROBOTS: dict[str, Robot] = {robot.name: robot for robot in (PUMA560, JS10)}


def get_robot(name: str) -> Robot:
    """The robot called ``name``; ValueError naming the known ones otherwise."""
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}"
        ) from None


def dh_transform(a: float, alpha: float, d: float, beta: float) -> np.ndarray:
    """The report's link matrix ``A_{i-1,i}`` (section 2.1.1): pose of frame i in frame i-1."""
    cb, sb = np.cos(beta), np.sin(beta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [cb, -ca * sb, sa * sb, a * cb],
            [sb, ca * cb, -sa * cb, a * sb],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def check_q(robot: Robot, q: np.ndarray | list[float]) -> np.ndarray:
    """``q`` as a float array of length ``robot.n_joints``; ValueError on a wrong length
    or a non-finite entry."""
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.n_joints,):
        raise ValueError(f"{robot.name} needs q of shape ({robot.n_joints},), got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"q must be finite, got {q.tolist()}")
    return q


def forward_kinematics(robot: Robot, q: np.ndarray | list[float]) -> np.ndarray:
    """Poses of DH frames 0..n in frame 0: array (n+1, 4, 4); entry i is ``A_{0,i}(q)``."""
    q = check_q(robot, q)
    frames = np.empty((robot.n_joints + 1, 4, 4))
    frames[0] = np.eye(4)
    for i, (link, qi) in enumerate(zip(robot.links, q, strict=True)):
        frames[i + 1] = frames[i] @ dh_transform(link.a, link.alpha, link.d, qi)
    return frames


def point_jacobian(
    robot: Robot, q: np.ndarray | list[float], point_in_hand: np.ndarray
) -> np.ndarray:
    """Jacobian (3, n) of a point fixed in frame n (coordinates ``point_in_hand``, m) with
    respect to q, expressed in frame 0: column i is ``Z_{i-1} x (p - O_{i-1})``, m/rad."""
    frames = forward_kinematics(robot, q)
    p = frames[-1, :3, :3] @ np.asarray(point_in_hand, dtype=float) + frames[-1, :3, 3]
    axes = frames[:-1, :3, 2]
    origins = frames[:-1, :3, 3]
    return np.cross(axes, p - origins).T


def geometric_jacobian(robot: Robot, q: np.ndarray | list[float]) -> np.ndarray:
    """Geometric Jacobian (6, n) of frame n in frame 0: rows 0-2 the linear velocity of
    O_n (m/rad), rows 3-5 the angular velocity (rad/rad), as Corke's ``jacob0``."""
    frames = forward_kinematics(robot, q)
    axes = frames[:-1, :3, 2]
    origins = frames[:-1, :3, 3]
    linear = np.cross(axes, frames[-1, :3, 3] - origins).T
    return np.vstack([linear, axes.T])
