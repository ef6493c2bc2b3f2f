"""The world around the arm: lights, floor and pedestal, the fixed camera (nearer in the
pose-observable variant) and the scene (video) camera, the landmark board and the far
landmark."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.kinematics import Robot
from pkm_gym.mjcf_builder.dimensions import (
    FAR_LANDMARK_DISTANCE,
    FIXED_CAMERA_FOVY_DEG,
    GROUP_FAR_LANDMARK,
    GROUP_LANDMARKS,
    GROUP_SCENE,
    LANDMARK_RADIUS,
    LANDMARKS_ON_BOARD,
    POSE_CAMERA_DISTANCE,
    SCENE_CAMERA_DISTANCE,
    SCENE_CAMERA_TURN_DEG,
)
from pkm_gym.mjcf_builder.elements import BOX, CYLINDER, num, rod, vec
from pkm_gym.registry import MARKER_COLOURS
from pkm_gym.robots.style import ArmStyle


def _scene_camera_eye(fixed_eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The scene (video) camera: the fixed camera's view turned 70 deg about the
    vertical through its target and brought to 0.9 of its distance, so that videos show
    the arm from a second side and larger."""
    turn = np.radians(SCENE_CAMERA_TURN_DEG)
    rotation = np.array(
        [[np.cos(turn), -np.sin(turn), 0.0], [np.sin(turn), np.cos(turn), 0.0], [0, 0, 1.0]]
    )
    return target + SCENE_CAMERA_DISTANCE * (rotation @ (fixed_eye - target))


def _look_at_xyaxes(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """MuJoCo camera ``xyaxes`` (x right, y up, looking along -z) for a camera at
    ``eye`` looking at ``target`` with the world z axis up."""
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right = right / np.linalg.norm(right)
    up = np.cross(right, forward)
    return np.concatenate([right, up])


def _add_fixed_camera(spec: mujoco.MjSpec, name: str, eye: np.ndarray, target: np.ndarray) -> None:
    camera = spec.worldbody.add_camera(name=name, pos=vec(eye), fovy=FIXED_CAMERA_FOVY_DEG)
    camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    camera.alt.xyaxes = vec(_look_at_xyaxes(eye, target))


def fixed_camera_eye(style: ArmStyle, pose_observable: bool = False) -> np.ndarray:
    """Where the fixed camera is (world, m): the style's eye, or in the pose-observable
    variant ``POSE_CAMERA_DISTANCE`` of the way from the style's target to it."""
    eye, target = np.array(style.fixed_camera_eye), np.array(style.fixed_camera_target)
    return target + POSE_CAMERA_DISTANCE * (eye - target) if pose_observable else eye


def add_scene(spec: mujoco.MjSpec, robot: Robot, style: ArmStyle, pose_observable: bool) -> None:
    """Lights, floor, pedestal, fixed and scene cameras (the scene camera placed from the
    standard fixed camera in either variant), landmark board, far landmark."""
    world = spec.worldbody
    shoulder = robot.base_in_world[2, 3]
    world.add_light(
        name="key", pos=[1.5, -1, 4], dir=[-0.3, 0.2, -1], castshadow=True, diffuse=[0.6] * 3
    )
    world.add_light(
        name="fill", pos=[-2, 2, 3], dir=[0.5, -0.5, -1], castshadow=False, diffuse=[0.25] * 3
    )
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[4, 4, 0.1],
        material="floor",
        group=GROUP_SCENE,
    )
    for name, top, radius in (
        ("pedestal", shoulder - style.pedestal_top, style.pedestal_radius),
        ("base_plate", 0.02, style.pedestal_radius * 2.0),
    ):
        world.add_geom(
            name=name,
            type=CYLINDER,
            fromto=[0, 0, 0, 0, 0, num(top)],
            size=[num(radius), 0, 0],
            material="accent",
            group=GROUP_SCENE,
        )
    eye = np.array(style.fixed_camera_eye)
    target = np.array(style.fixed_camera_target)
    _add_fixed_camera(spec, "fixed_cam", fixed_camera_eye(style, pose_observable), target)
    _add_fixed_camera(spec, "scene_cam", _scene_camera_eye(eye, target), target)
    board = world.add_body(name="landmark_board", pos=vec(style.board_centre))
    board.add_geom(
        type=BOX,
        pos=[0, 0, 0.003],
        size=[0.16, 0.16, 0.003],
        material="board",
        group=GROUP_LANDMARKS,
    )
    for i, pos in enumerate(LANDMARKS_ON_BOARD):
        lifted = (pos[0], pos[1], pos[2] + 0.006 + LANDMARK_RADIUS)
        if pos[2] > 0:
            rod(board, CYLINDER, (pos[0], pos[1], 0.006), lifted, 0.004, "steel", GROUP_LANDMARKS)
        board.add_site(
            name=f"landmark{i}",
            pos=vec(lifted),
            size=[LANDMARK_RADIUS, 0.005, 0.005],
            material=f"mark_{MARKER_COLOURS[i]}",
            group=GROUP_LANDMARKS,
        )
    base = robot.base_in_world
    far = base[:3, :3] @ np.array([0.0, FAR_LANDMARK_DISTANCE, 0.0]) + base[:3, 3]
    world.add_site(
        name="landmark_far",
        pos=vec(far),
        size=[0.1, 0.005, 0.005],
        material="mark_red",
        group=GROUP_FAR_LANDMARK,
    )
