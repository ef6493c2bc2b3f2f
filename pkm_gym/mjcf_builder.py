"""Generate the MJCF scene of each arm from its DH table (``pkm_gym.kinematics``).

Body i carries DH frame i: its pose in body i-1 is ``A_{i-1,i}(0)`` and its hinge turns
about ``Z_{i-1}`` through ``O_{i-1}`` (both written in frame i), so MuJoCo's qpos is the
DH joint variable, with no offset and the same sign. Run
``python -m pkm_gym.mjcf_builder`` to rewrite ``assets/mjcf``; a test fails whenever the
committed files differ from what this module generates.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pkm_gym.kinematics import Robot, dh_transform
from pkm_gym.registry import MARKER_COLOURS, MARKERS
from pkm_gym.robots import ROBOTS

# Hand markers in frame 6 (m): 0-2 an equilateral triangle in the plane z6 = 0.02 (the
# report's three coplanar points), 3 raised 8 cm above it so the four are not coplanar.
MARKER_RADIUS = 0.02
MARKERS_IN_HAND = (
    (0.09, 0.0, 0.02),
    (-0.045, 0.077942286340599, 0.02),
    (-0.045, -0.077942286340599, 0.02),
    (0.06, 0.0, 0.10),
)
# Wrist camera in frame 6 (m): beyond every hand marker, looking along +Z6.
WRIST_CAMERA_POS = (0.0, 0.0, 0.125)
WRIST_CAMERA_FOVY_DEG = 60.0
FIXED_CAMERA_FOVY_DEG = 45.0
# Scene (video) camera relative to the fixed camera: turned about the vertical through
# the fixed camera's target, and at this fraction of its distance.
SCENE_CAMERA_TURN_DEG = 70.0
SCENE_CAMERA_DISTANCE = 0.9

# Geom groups: the renderer hides a group to leave objects out of a feature frame.
GROUP_ARM = 0
GROUP_SCENE = 1
GROUP_MARKERS = 2
GROUP_LANDMARKS = 3
GROUP_FAR_LANDMARK = 4

# Landmark board on the floor in front of each arm, landmarks in its plane (0-2) and one
# on a 6 cm post (3), board coordinates in m.
LANDMARK_RADIUS = 0.018
LANDMARKS_ON_BOARD = (
    (0.08, 0.0, 0.0),
    (-0.04, 0.069282032302755, 0.0),
    (-0.04, -0.069282032302755, 0.0),
    (0.0, 0.0, 0.06),
)
# The report's eye-in-hand example (section 2.2.3): one landmark about 10 m from the
# base along y0, here at shoulder height.
FAR_LANDMARK_DISTANCE = 10.0


@dataclass(frozen=True)
class LinkLook:
    """Visual shape of one link, in m: a joint housing (cylinder about Z_{i-1} from
    ``housing_from`` to ``housing_to`` along the axis, measured from O_{i-1}) and the
    radius of the capsules that follow the DH offsets d_i and a_i."""

    housing_radius: float
    housing_from: float
    housing_to: float
    bone_radius: float


@dataclass(frozen=True)
class Inertial:
    """Mass (kg) and principal inertias (kg m^2) of a link; its centre of mass is put at
    the middle of the link's longest DH segment (``_link_centre``)."""

    mass: float
    diag: tuple[float, float, float]


@dataclass(frozen=True)
class ArmStyle:
    """Everything about a model that is not in the DH table: looks, masses, cameras."""

    arm_rgba: tuple[float, float, float, float]
    accent_rgba: tuple[float, float, float, float]
    pedestal_radius: float
    pedestal_top: float  # height of the pedestal top below the shoulder, m
    links: tuple[LinkLook, ...]
    inertials: tuple[Inertial, ...] | None  # None: MuJoCo computes them from the geoms
    armature: tuple[float, ...]  # reflected motor inertia per joint, kg m^2
    kp: tuple[float, ...]  # position-actuator stiffness, N m/rad
    damping: tuple[float, ...]  # joint damping, N m s/rad
    fixed_camera_eye: tuple[float, float, float]  # world, m
    fixed_camera_target: tuple[float, float, float]  # world, m
    board_centre: tuple[float, float, float]  # world, m
    notes: str


# Reflected motor inertias Jm * G^2 from Corke's Puma560 (Robotics Toolbox: Jm = 200e-6,
# 200e-6, 200e-6, 33e-6, 33e-6, 33e-6 kg m^2; G = 62.6111, 107.815, 53.7063, 76.0364,
# 71.923, 76.686), rounded.
PUMA_ARMATURE = (0.78, 2.32, 0.58, 0.19, 0.17, 0.19)

STYLES: dict[str, ArmStyle] = {
    "puma560": ArmStyle(
        arm_rgba=(0.86, 0.84, 0.78, 1.0),
        accent_rgba=(0.25, 0.27, 0.3, 1.0),
        pedestal_radius=0.1,
        pedestal_top=0.17,
        links=(
            LinkLook(0.125, -0.17, 0.09, 0.0),  # trunk: J1 drum on the pedestal
            LinkLook(0.105, 0.02, 0.25, 0.082),  # shoulder J2 and the upper arm
            LinkLook(0.075, 0.07, 0.23, 0.03),  # elbow J3
            LinkLook(0.055, -0.06, 0.12, 0.042),  # forearm (rolls with J4)
            LinkLook(0.038, -0.045, 0.045, 0.0),  # wrist J5
            LinkLook(0.03, 0.0, 0.02, 0.028),  # flange J6
        ),
        # Masses and principal inertias: Corke's Puma560 (Armstrong, Khatib and Burdick
        # 1986). Two are invalid as published and were fixed: link 1 has m = 0 and
        # I = (0, 0.35, 0) (only its J1-axis inertia is given), here 1 kg on the J1 axis
        # with I = (0.18, 0.18, 0.35), which leaves the joint dynamics unchanged; link 3's
        # I = (0.066, 0.086, 0.0125) breaks the triangle inequality, here Izz = 0.02, the
        # smallest value that meets it. Corke's centres of mass are in his differently
        # signed DH frames and are not carried over: each centre sits on the link's
        # bone, at the middle of its longest segment.
        inertials=(
            Inertial(1.0, (0.18, 0.18, 0.35)),
            Inertial(17.4, (0.13, 0.524, 0.539)),
            Inertial(4.8, (0.066, 0.086, 0.02)),
            Inertial(0.82, (1.8e-3, 1.3e-3, 1.8e-3)),
            Inertial(0.34, (0.3e-3, 0.4e-3, 0.3e-3)),
            Inertial(0.09, (0.15e-3, 0.15e-3, 0.04e-3)),
        ),
        armature=PUMA_ARMATURE,
        kp=(1500.0, 3000.0, 1000.0, 100.0, 100.0, 100.0),
        damping=(140.0, 250.0, 70.0, 9.0, 9.0, 9.0),
        fixed_camera_eye=(1.9, -1.75, 1.75),
        fixed_camera_target=(0.15, 0.1, 0.7),
        board_centre=(0.55, 0.15, 0.0),
        notes="Visual shapes sized from the DH link lengths; gains chosen for stability.",
    ),
    "js10": ArmStyle(
        arm_rgba=(0.9, 0.88, 0.82, 1.0),
        accent_rgba=(0.22, 0.22, 0.24, 1.0),
        pedestal_radius=0.19,
        pedestal_top=0.26,
        links=(
            LinkLook(0.17, -0.26, 0.06, 0.08),  # turret J1 and its 100 mm offset
            LinkLook(0.11, -0.13, 0.13, 0.08),  # shoulder J2 and the upper arm
            LinkLook(0.085, -0.11, 0.11, 0.0),  # elbow J3
            LinkLook(0.065, 0.0, 0.16, 0.048),  # forearm (rolls with J4)
            LinkLook(0.045, -0.05, 0.05, 0.0),  # wrist J5
            LinkLook(0.035, 0.0, 0.02, 0.03),  # flange J6
        ),
        inertials=None,
        armature=PUMA_ARMATURE,
        kp=(2500.0, 5000.0, 1500.0, 150.0, 150.0, 150.0),
        damping=(200.0, 400.0, 100.0, 12.0, 12.0, 12.0),
        fixed_camera_eye=(2.5, -2.3, 2.1),
        fixed_camera_target=(0.3, 0.1, 0.6),
        board_centre=(0.8, 0.2, 0.0),
        notes=(
            "APPROXIMATE: no published masses; MuJoCo derives them from the visual "
            "shapes at the density of water. Armature borrowed from the PUMA 560."
        ),
    ),
}


def _num(x: float) -> str:
    """A number as MJCF text, rounded to 1e-12 so the files are stable across platforms."""
    value = round(float(x), 12) + 0.0
    return f"{value:.12g}"


def _vec(values: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(_num(v) for v in values)


def _quat(rotation: np.ndarray) -> np.ndarray:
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


def _capsule(start: np.ndarray, end: np.ndarray, radius: float, material: str) -> str:
    return (
        f'<geom type="capsule" fromto="{_vec(start)} {_vec(end)}" size="{_num(radius)}" '
        f'material="{material}"/>'
    )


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


def _link_geoms(link_index: int, robot: Robot, style: ArmStyle) -> list[str]:
    """Geoms of link i in frame i: joint housing about Z_{i-1}, then the d and a bones."""
    link = robot.links[link_index]
    look = style.links[link_index]
    joint_pos, axis = _joint_in_link(robot, link_index)
    knee = joint_pos + link.d * axis  # where X_i meets Z_{i-1}
    geoms = []
    housing_start = joint_pos + look.housing_from * axis
    housing_end = joint_pos + look.housing_to * axis
    material = "accent" if link_index in (0, 4) else "arm"
    geoms.append(
        f'<geom type="cylinder" fromto="{_vec(housing_start)} {_vec(housing_end)}" '
        f'size="{_num(look.housing_radius)}" material="{material}"/>'
    )
    if look.bone_radius > 0 and abs(link.d) > 1e-9:
        geoms.append(_capsule(joint_pos, knee, look.bone_radius, "arm"))
    if look.bone_radius > 0 and abs(link.a) > 1e-9:
        geoms.append(_capsule(knee, np.zeros(3), look.bone_radius, "arm"))
    return geoms


def _hand_geoms() -> list[str]:
    """Gripper, marker stalks, markers and the wrist camera, all in frame 6."""
    lines = [
        '<geom type="box" pos="0 0 0.02" size="0.035 0.05 0.012" material="accent"/>',
        '<geom type="box" pos="0 0.028 0.06" size="0.012 0.007 0.03" material="steel"/>',
        '<geom type="box" pos="0 -0.028 0.06" size="0.012 0.007 0.03" material="steel"/>',
        '<geom type="cylinder" fromto="0 0 0.03 0 0 0.1" size="0.008" material="steel"/>',
        '<geom type="box" pos="0 0 0.108" size="0.02 0.02 0.012" material="accent"/>',
    ]
    for i, pos in enumerate(MARKERS_IN_HAND):
        start = (0.0, 0.0, pos[2]) if i < 3 else (pos[0], 0.0, 0.02)
        lines.append(
            f'<geom type="cylinder" fromto="{_vec(start)} {_vec(pos)}" size="0.005" '
            'material="steel"/>'
        )
        lines.append(
            f'<site name="marker{i}" pos="{_vec(pos)}" size="{_num(MARKER_RADIUS)}" '
            f'material="mark_{MARKER_COLOURS[i]}" group="{GROUP_MARKERS}"/>'
        )
    lines.append(
        f'<camera name="wrist_cam" pos="{_vec(WRIST_CAMERA_POS)}" xyaxes="1 0 0 0 -1 0" '
        f'fovy="{_num(WRIST_CAMERA_FOVY_DEG)}"/>'
    )
    return lines


def _frame_site(index: int) -> str:
    return f'<site name="frame{index}" size="0.01" rgba="1 1 1 0" group="5"/>'


def _materials() -> list[str]:
    lines = []
    for marker in MARKERS:
        lines.append(
            f'<material name="mark_{marker.colour}" rgba="{_vec(marker.mjcf_rgb)} 1" '
            'emission="1" specular="0" '
            'shininess="0"/>'
        )
    return lines


def build_mjcf(robot: Robot) -> str:
    """The complete MJCF scene of ``robot``: floor, lights, pedestal, arm, fixed and
    wrist cameras, landmark board and the far landmark."""
    style = STYLES[robot.name]
    base = robot.base_in_world
    shoulder = base[2, 3]
    eye = np.array(style.fixed_camera_eye)
    xyaxes = _look_at_xyaxes(eye, np.array(style.fixed_camera_target))
    out: list[str] = []
    emit = out.append
    emit(f"<!-- {robot.title}: generated by pkm_gym.mjcf_builder from the DH table in")
    emit("     pkm_gym/kinematics.py. Do not edit; regenerate. -->")
    emit(f"<!-- Kinematics: {robot.source} -->")
    emit(f"<!-- Model: {style.notes} -->")
    emit(f'<mujoco model="{robot.name}">')
    emit('  <compiler angle="radian" autolimits="true"/>')
    emit('  <option timestep="0.002" integrator="implicitfast"/>')
    emit(f'  <statistic extent="2" center="0 0 {_num(shoulder)}"/>')
    emit("  <visual>")
    emit('    <global offwidth="1920" offheight="1440"/>')
    emit('    <quality shadowsize="2048" offsamples="4"/>')
    emit('    <map znear="0.01" zfar="15"/>')
    emit('    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35"/>')
    emit("  </visual>")
    emit("  <asset>")
    emit(
        '    <texture name="grid" type="2d" builtin="checker" width="512" height="512" '
        'rgb1="0.42 0.43 0.45" rgb2="0.36 0.37 0.39"/>'
    )
    emit(
        '    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.6 0.66" '
        'rgb2="0.12 0.13 0.16" width="256" height="1536"/>'
    )
    emit('    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>')
    emit(f'    <material name="arm" rgba="{_vec(style.arm_rgba)}" specular="0.3"/>')
    emit(f'    <material name="accent" rgba="{_vec(style.accent_rgba)}" specular="0.2"/>')
    emit('    <material name="steel" rgba="0.55 0.56 0.58 1" specular="0.5"/>')
    emit('    <material name="board" rgba="0.93 0.93 0.93 1" specular="0"/>')
    for line in _materials():
        emit("    " + line)
    emit("  </asset>")
    emit("  <default>")
    emit('    <geom contype="0" conaffinity="0" group="0"/>')
    emit("  </default>")
    emit("  <worldbody>")
    emit(
        '    <light name="key" pos="1.5 -1 4" dir="-0.3 0.2 -1" castshadow="true" '
        'diffuse="0.6 0.6 0.6"/>'
    )
    emit(
        '    <light name="fill" pos="-2 2 3" dir="0.5 -0.5 -1" castshadow="false" '
        'diffuse="0.25 0.25 0.25"/>'
    )
    emit(
        f'    <geom name="floor" type="plane" size="4 4 0.1" material="floor" '
        f'group="{GROUP_SCENE}"/>'
    )
    emit(
        f'    <geom name="pedestal" type="cylinder" fromto="0 0 0 0 0 '
        f'{_num(shoulder - style.pedestal_top)}" size="{_num(style.pedestal_radius)}" '
        f'material="accent" group="{GROUP_SCENE}"/>'
    )
    emit(
        f'    <geom name="base_plate" type="cylinder" fromto="0 0 0 0 0 0.02" '
        f'size="{_num(style.pedestal_radius * 2.0)}" material="accent" '
        f'group="{GROUP_SCENE}"/>'
    )
    emit(
        f'    <camera name="fixed_cam" pos="{_vec(eye)}" xyaxes="{_vec(xyaxes)}" '
        f'fovy="{_num(FIXED_CAMERA_FOVY_DEG)}"/>'
    )
    scene_eye = _scene_camera_eye(eye, np.array(style.fixed_camera_target))
    emit(
        f'    <camera name="scene_cam" pos="{_vec(scene_eye)}" '
        f'xyaxes="{_vec(_look_at_xyaxes(scene_eye, np.array(style.fixed_camera_target)))}" '
        f'fovy="{_num(FIXED_CAMERA_FOVY_DEG)}"/>'
    )
    emit(f'    <body name="landmark_board" pos="{_vec(style.board_centre)}">')
    emit(
        f'      <geom type="box" pos="0 0 0.003" size="0.16 0.16 0.003" material="board" '
        f'group="{GROUP_LANDMARKS}"/>'
    )
    for i, pos in enumerate(LANDMARKS_ON_BOARD):
        lifted = (pos[0], pos[1], pos[2] + 0.006 + LANDMARK_RADIUS)
        if pos[2] > 0:
            emit(
                f'      <geom type="cylinder" fromto="{_num(pos[0])} {_num(pos[1])} 0.006 '
                f'{_vec(lifted)}" size="0.004" material="steel" '
                f'group="{GROUP_LANDMARKS}"/>'
            )
        emit(
            f'      <site name="landmark{i}" pos="{_vec(lifted)}" '
            f'size="{_num(LANDMARK_RADIUS)}" material="mark_{MARKER_COLOURS[i]}" '
            f'group="{GROUP_LANDMARKS}"/>'
        )
    emit("    </body>")
    far = base[:3, :3] @ np.array([0.0, FAR_LANDMARK_DISTANCE, 0.0]) + base[:3, 3]
    emit(
        f'    <site name="landmark_far" pos="{_vec(far)}" size="0.1" '
        f'material="mark_red" group="{GROUP_FAR_LANDMARK}"/>'
    )
    emit(f'    <body name="base" pos="{_vec(base[:3, 3])}" quat="{_vec(_quat(base[:3, :3]))}">')
    emit("      " + _frame_site(0))
    indent = "      "
    for i, link in enumerate(robot.links):
        a_zero = dh_transform(link.a, link.alpha, link.d, 0.0)
        joint_pos, axis = _joint_in_link(robot, i)
        emit(
            f'{indent}<body name="link{i + 1}" pos="{_vec(a_zero[:3, 3])}" '
            f'quat="{_vec(_quat(a_zero[:3, :3]))}" gravcomp="1">'
        )
        inner = indent + "  "
        if style.inertials is not None:
            inertial = style.inertials[i]
            emit(
                f'{inner}<inertial pos="{_vec(_link_centre(robot, i))}" '
                f'mass="{_num(inertial.mass)}" '
                f'diaginertia="{_vec(inertial.diag)}"/>'
            )
        emit(
            f'{inner}<joint name="joint{i + 1}" type="hinge" pos="{_vec(joint_pos)}" '
            f'axis="{_vec(axis)}" '
            f'range="{_num(link.q_min)} {_num(link.q_max)}" '
            f'armature="{_num(style.armature[i])}" damping="{_num(style.damping[i])}"/>'
        )
        for geom in _link_geoms(i, robot, style):
            emit(inner + geom)
        emit(inner + _frame_site(i + 1))
        if i == robot.n_joints - 1:
            emit(f'{inner}<site name="ee" size="0.01" rgba="1 1 1 0" group="5"/>')
            for line in _hand_geoms():
                emit(inner + line)
        indent = inner
    for _ in robot.links:
        indent = indent[:-2]
        emit(f"{indent}</body>")
    emit("    </body>")
    emit("  </worldbody>")
    emit("  <actuator>")
    for i, link in enumerate(robot.links):
        emit(
            f'    <position name="act{i + 1}" joint="joint{i + 1}" '
            f'kp="{_num(style.kp[i])}" ctrlrange="{_num(link.q_min)} {_num(link.q_max)}"/>'
        )
    emit("  </actuator>")
    emit("</mujoco>")
    return "\n".join(out) + "\n"


def write_models(directory: Path) -> list[Path]:
    """Write ``<robot>.xml`` for every robot into ``directory``; returns the paths."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, robot in ROBOTS.items():
        path = directory / f"{name}.xml"
        path.write_text(build_mjcf(robot))
        paths.append(path)
    return paths


def main() -> None:
    """Regenerate the committed models: ``python -m pkm_gym.mjcf_builder [DIR]``."""
    from pkm_gym.assets import SOURCE_MJCF_DIR

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("directory", nargs="?", type=Path, default=SOURCE_MJCF_DIR)
    args = parser.parse_args()
    for path in write_models(args.directory):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
