"""Task families as named data: a ``TaskSpec`` says which joints move, where the others
are held, the ranges the controlled ones are drawn from, and what a viewable
configuration must satisfy. ``task_spec`` chooses the named variant (the report's 2-DOF
arm of Table 2.1, its far landmark, the wrist-bent 3-joint eye-in-hand pose) from the
env's options and refuses combinations that could never produce a task."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pkm_gym.kinematics import Robot
from pkm_gym.mjcf_builder import fixed_camera_eye
from pkm_gym.registry import EYE_IN_HAND, View
from pkm_gym.robots import get_style
from pkm_gym.robots.style import ArmStyle

# The report's 2-DOF arm, Table 2.1: J3 = pi/2, J4..J6 = 0 (rad).
TABLE_2_1_HELD = (0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0)
# The pose-observable family: every tracked point at most this multiple of the nearer
# fixed camera's distance to its target in front of it, so that the hand works where
# the image fixes its depth (docs/environments.md).
POSE_DEPTH_FACTOR = 1.2


@dataclass(frozen=True)
class TaskSpec:
    """One task family. Joint values in rad (all of the arm's joints); ``q_low`` and
    ``q_high`` bound the draws of the controlled joints ``active``; the others stay at
    ``held_q``. A configuration is viewable when every tracked point lies ``margin_px``
    inside the image and ``min_depth`` to ``max_depth`` m in front of the camera (every
    depth, but in the pose-observable family), the camera at least
    ``min_camera_height`` m above the floor (no grazing views of the board), and, with
    ``line_of_sight``, no geom hides a point."""

    name: str
    description: str
    active: tuple[int, ...]
    held_q: tuple[float, ...]
    q_low: tuple[float, ...]
    q_high: tuple[float, ...]
    margin_px: float
    min_camera_height: float
    line_of_sight: bool
    min_depth: float = 0.15
    max_depth: float = np.inf
    #: Image features: no tracked point's disc may overlap another's in the image (a
    #: nearer marker would hide part of a farther one from the detector).
    disjoint_discs: bool = False

    @property
    def n_joints(self) -> int:
        """Number of controlled joints."""
        return len(self.active)

    def bounds(self, centre: np.ndarray | None = None, radius: float | None = None):
        """Draw bounds (low, high), rad, all joints: the controlled joints' ranges, cut to
        ``centre +- radius`` per joint when both are given; held joints pinned."""
        active = list(self.active)
        low, high = np.array(self.held_q), np.array(self.held_q)
        low[active], high[active] = np.array(self.q_low)[active], np.array(self.q_high)[active]
        if centre is not None and radius is not None:
            low[active] = np.maximum(low[active], centre[active] - radius)
            high[active] = np.minimum(high[active], centre[active] + radius)
        return low, high


def task_spec(
    robot: Robot,
    view: View,
    n_joints: int,
    n_points: int,
    landmarks: str,
    margin_px: float,
    features: str = "model",
    pose_observable: bool = False,
) -> TaskSpec:
    """The named task family for these env options; ValueError for a combination that
    could never produce a task, saying what would work. ``pose_observable``: the tracked
    points within ``pose_max_depth`` m of the camera (the variant model's nearer one)."""
    n = robot.n_joints
    if n_joints > n:
        raise ValueError(f"n_joints={n_joints}, but {robot.name} has {n} joints")
    style = get_style(robot.name)
    if n_joints == 2 and not style.report_two_dof:
        raise ValueError(
            f"n_joints=2 is the report's 2-DOF arm (Table 2.1, a PUMA-like 6-joint arm); "
            f"{robot.name} takes n_joints=3 or more"
        )
    held_q = (0.0,) * n if style.held_q is None else tuple(style.held_q)
    low, high = tuple(robot.q_min), tuple(robot.q_max)
    base = TaskSpec(
        name="standard",
        description=f"the first {n_joints} joints of the arm move, the rest held",
        active=tuple(range(n_joints)),
        held_q=held_q,
        q_low=low,
        q_high=high,
        margin_px=margin_px,
        min_camera_height=0.2 if view == EYE_IN_HAND else -np.inf,
        line_of_sight=True,
        max_depth=pose_max_depth(robot) if pose_observable else np.inf,
        disjoint_discs=features == "image",
    )
    if landmarks == "far":
        return _far_landmark(base, view, n_points)
    if n_points == 1 and n_joints != 2:
        raise ValueError("n_markers=1 gives 2 features: use it with n_joints=2")
    if view == EYE_IN_HAND and n_joints == 2:
        raise ValueError(
            "n_joints=2 with the wrist camera needs landmarks='far' and n_markers=1 "
            "(the board landmarks leave the view of a 2-joint arm)"
        )
    if n_joints == 2:
        # With one point it is the frame 6 origin, inside the wrist: no line-of-sight test.
        return replace(
            base,
            name="two_dof",
            description="the report's 2-DOF arm (Table 2.1), fixed camera",
            held_q=TABLE_2_1_HELD,
            line_of_sight=n_points != 1,
        )
    if view == EYE_IN_HAND and n_joints == 3:
        return _wrist_bent(base, style)
    return base


def _far_landmark(base: TaskSpec, view: View, n_points: int) -> TaskSpec:
    """The report's far landmark seen from the wrist, from the standard family ``base``;
    ValueError unless the options are that example's."""
    if view != EYE_IN_HAND or n_points != 1 or base.n_joints != 2:
        raise ValueError(
            'landmarks="far" is the single far landmark of the eye-in-hand example: '
            "needs camera='eye_in_hand', n_joints=2 and n_markers=1"
        )
    # The report's example (section 2.2.3): J1 and J2 over a quarter revolution about
    # the pose that points the stretched arm (and camera) along y0 at the landmark.
    held = (np.pi / 2, 0.0, *TABLE_2_1_HELD[2:])
    low, high = base.q_low, base.q_high
    return replace(
        base,
        name="far_landmark",
        description="the report's far landmark seen from the wrist (section 2.2.3)",
        held_q=held,
        q_low=(held[0] - np.pi / 4, held[1] - np.pi / 4, *low[2:]),
        q_high=(held[0] + np.pi / 4, held[1] + np.pi / 4, *high[2:]),
    )


def _wrist_bent(base: TaskSpec, style: ArmStyle) -> TaskSpec:
    """The 3-joint eye-in-hand family from the standard ``base``: the wrist held bent
    down, at the style's ``wrist_bent_q`` or else with J5 = 90 deg."""
    # Wrist bent by J5 = 90 deg so that the camera looks down at the board from
    # some 30 times more arm poses than with J5 = 0 (docs/design-checks.md).
    held = list(base.held_q if style.wrist_bent_q is None else style.wrist_bent_q)
    if style.wrist_bent_q is None:
        held[4] = np.pi / 2
    return replace(
        base,
        name="wrist_bent",
        description="3 arm joints move; the wrist is bent down by J5 = 90 deg",
        held_q=tuple(held),
    )


def pose_max_depth(robot: Robot) -> float:
    """The pose-observable family's largest depth of a tracked point, m:
    ``POSE_DEPTH_FACTOR`` times the variant's fixed camera's distance to its target."""
    style = get_style(robot.name)
    distance = np.linalg.norm(fixed_camera_eye(style, True) - np.array(style.fixed_camera_target))
    return POSE_DEPTH_FACTOR * float(distance)
