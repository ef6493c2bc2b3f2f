"""The arm in the scene: a body per DH frame, its hinge and its geoms (joint housing and
bones), the hand with its markers and the wrist camera, and a position actuator per
joint."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.kinematics import Robot, dh_transform
from pkm_gym.mjcf_builder.dimensions import (
    GROUP_FRAMES,
    GROUP_MARKERS,
    MARKER_RADIUS,
    MARKERS_IN_HAND,
    POSE_MARKERS_IN_HAND,
    WRIST_CAMERA_FOVY_DEG,
    WRIST_CAMERA_POS,
)
from pkm_gym.mjcf_builder.elements import BOX, CAPSULE, CYLINDER, num, quat, rod, vec
from pkm_gym.registry import MARKER_COLOURS
from pkm_gym.robots.style import ArmStyle


def _joint_in_link(robot: Robot, link_index: int) -> tuple[np.ndarray, np.ndarray]:
    """O_{i-1} and Z_{i-1} written in frame i (m, unit vector): the hinge of link i."""
    link = robot.links[link_index]
    inverse = np.linalg.inv(dh_transform(link.a, link.alpha, link.d, 0.0))
    return inverse[:3, 3], inverse[:3, :3] @ np.array([0.0, 0.0, 1.0])


def _link_centre(robot: Robot, link_index: int) -> np.ndarray:
    """Middle of the longer of link i's two DH segments (d along Z_{i-1}, then a along
    X_i), in frame i, m; O_i where both are zero."""
    link = robot.links[link_index]
    joint_pos, axis = _joint_in_link(robot, link_index)
    knee = joint_pos + link.d * axis
    if max(abs(link.d), abs(link.a)) < 1e-9:
        return np.zeros(3)
    if abs(link.d) >= abs(link.a):
        return (joint_pos + knee) / 2.0
    return knee / 2.0


def _add_link_geoms(body: mujoco.MjsBody, robot: Robot, style: ArmStyle, i: int) -> None:
    """Geoms of link i in frame i: joint housing about Z_{i-1}, then the d and a bones."""
    link = robot.links[i]
    look = style.links[i]
    joint_pos, axis = _joint_in_link(robot, i)
    knee = joint_pos + link.d * axis  # where X_i meets Z_{i-1}
    housing_start = joint_pos + look.housing_from * axis
    housing_end = joint_pos + look.housing_to * axis
    material = "accent" if i in (0, 4) else "arm"
    rod(body, CYLINDER, housing_start, housing_end, look.housing_radius, material)
    if look.bone_radius > 0 and abs(link.d) > 1e-9:
        rod(body, CAPSULE, joint_pos, knee, look.bone_radius, "arm")
    if look.bone_radius > 0 and abs(link.a) > 1e-9:
        rod(body, CAPSULE, knee, np.zeros(3), look.bone_radius, "arm")


def _add_hand(body: mujoco.MjsBody, markers: tuple[tuple[float, float, float], ...]) -> None:
    """Gripper, marker stalks, ``markers`` (frame 6, m) and the wrist camera, in frame 6."""
    for pos, size, material in (
        ((0, 0, 0.02), (0.035, 0.05, 0.012), "accent"),
        ((0, 0.028, 0.06), (0.012, 0.007, 0.03), "steel"),
        ((0, -0.028, 0.06), (0.012, 0.007, 0.03), "steel"),
    ):
        body.add_geom(type=BOX, pos=pos, size=size, material=material)
    rod(body, CYLINDER, (0, 0, 0.03), (0, 0, 0.1), 0.008, "steel")
    body.add_geom(type=BOX, pos=[0, 0, 0.108], size=[0.02, 0.02, 0.012], material="accent")
    for i, pos in enumerate(markers):
        start = (0.0, 0.0, pos[2]) if i < 3 else (pos[0], 0.0, markers[0][2])
        rod(body, CYLINDER, start, pos, 0.005, "steel")
        body.add_site(
            name=f"marker{i}",
            pos=vec(pos),
            size=[MARKER_RADIUS, 0.005, 0.005],
            material=f"mark_{MARKER_COLOURS[i]}",
            group=GROUP_MARKERS,
        )
    camera = body.add_camera(name="wrist_cam", pos=WRIST_CAMERA_POS, fovy=WRIST_CAMERA_FOVY_DEG)
    camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    camera.alt.xyaxes = [1.0, 0.0, 0.0, 0.0, -1.0, 0.0]


def _add_frame_site(body: mujoco.MjsBody, name: str) -> None:
    """An invisible site at the body's origin (a DH frame, or the end effector)."""
    body.add_site(name=name, size=[0.01, 0.005, 0.005], rgba=[1, 1, 1, 0], group=GROUP_FRAMES)


def add_arm(spec: mujoco.MjSpec, robot: Robot, style: ArmStyle, pose_observable: bool) -> None:
    """The base at DH frame 0, one body per DH frame with its hinge, the hand (with the
    variant's markers) on the last, and a position actuator per joint."""
    base = robot.base_in_world
    body = spec.worldbody.add_body(name="base", pos=vec(base[:3, 3]), quat=vec(quat(base[:3, :3])))
    _add_frame_site(body, "frame0")
    for i, link in enumerate(robot.links):
        a_zero = dh_transform(link.a, link.alpha, link.d, 0.0)
        body = body.add_body(
            name=f"link{i + 1}",
            pos=vec(a_zero[:3, 3]),
            quat=vec(quat(a_zero[:3, :3])),
            gravcomp=1.0,
        )
        if style.inertials is not None:
            body.explicitinertial = True
            body.ipos = vec(_link_centre(robot, i))
            body.mass = num(style.inertials[i].mass)
            body.inertia = vec(style.inertials[i].diag)
        joint_pos, axis = _joint_in_link(robot, i)
        body.add_joint(
            name=f"joint{i + 1}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            pos=vec(joint_pos),
            axis=vec(axis),
            range=[num(link.q_min), num(link.q_max)],
            armature=num(style.armature[i]),
            damping=num(style.damping[i]),
        )
        _add_link_geoms(body, robot, style, i)
        _add_frame_site(body, f"frame{i + 1}")
    _add_frame_site(body, "ee")
    _add_hand(body, POSE_MARKERS_IN_HAND if pose_observable else MARKERS_IN_HAND)
    for i, link in enumerate(robot.links):
        actuator = spec.add_actuator(
            name=f"act{i + 1}",
            target=f"joint{i + 1}",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrlrange=[num(link.q_min), num(link.q_max)],
        )
        actuator.set_to_position(kp=num(style.kp[i]))
