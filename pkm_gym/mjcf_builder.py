"""Build the MuJoCo scene of each arm with ``mujoco.MjSpec`` from its DH table and style.

Body i carries DH frame i: its pose in body i-1 is ``A_{i-1,i}(0)`` and its hinge turns
about ``Z_{i-1}`` through ``O_{i-1}`` (both written in frame i), so MuJoCo's qpos is the
DH joint variable, with no offset and the same sign. ``compile_model`` compiles a
robot's scene in memory; ``python -m pkm_gym.mjcf_builder`` rewrites ``assets/mjcf``
from ``MjSpec.to_xml``, and a test fails whenever the committed files differ from it.
Each robot has two scenes: ``<robot>.xml`` and the pose-observable variant
``<robot>_pose.xml`` (env option ``pose_observable``: a wider marker frame and a nearer
fixed camera; ``build_spec(..., pose_observable=True)``).
"""

from __future__ import annotations

import argparse
import ctypes
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import mujoco
import numpy as np

from pkm_gym.kinematics import Robot, dh_transform
from pkm_gym.registry import MARKER_COLOURS, MARKERS
from pkm_gym.robots import ROBOTS, STYLES
from pkm_gym.robots.style import ArmStyle

# Hand markers in frame 6 (m): 0-2 an equilateral triangle in the plane z6 = 0.02 (the
# report's three coplanar points), 3 raised 8 cm above it so the four are not coplanar.
MARKER_RADIUS = 0.02
MARKERS_IN_HAND = (
    (0.09, 0.0, 0.02),
    (-0.045, 0.077942286340599, 0.02),
    (-0.045, -0.077942286340599, 0.02),
    (0.06, 0.0, 0.10),
)
# The pose-observable variant's marker frame in frame 6 (m): the same four markers, the
# triangle's radius 0.2 m and the fourth 0.2 m above its plane (the standard ones: 0.09
# and 0.08 m), so that the image fixes depth and the tilts of the hand (docs/environments.md).
POSE_MARKERS_IN_HAND = (
    (0.2, 0.0, 0.02),
    (-0.1, 0.173205080757, 0.02),
    (-0.1, -0.173205080757, 0.02),
    (0.13, 0.0, 0.22),
)
#: The variant's fixed camera: on the standard one's line of sight, at this fraction of
#: its distance to the target it looks at.
POSE_CAMERA_DISTANCE = 0.4
POSE_SUFFIX = "_pose"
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
GROUP_FRAMES = 5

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

# Every number given to the spec is rounded to 1e-12 and to 12 significant digits, so
# that the files are stable across platforms. The XML is written with 17 significant
# digits, a lossless round trip of float64: a model read from its file equals the one
# compiled in memory bit for bit (12 digits left the camera quaternions 4e-13 apart).
DECIMALS = 12
SIGNIFICANT_DIGITS = 12
XML_DIGITS = 17

CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER
BOX = mujoco.mjtGeom.mjGEOM_BOX

# The committed models in a source checkout; the wheel carries them as
# pkm_gym/_assets/mjcf (see pyproject.toml).
SOURCE_MJCF_DIR = Path(__file__).resolve().parent.parent / "assets" / "mjcf"


def _num(x: float) -> float:
    """``x`` rounded to 1e-12, then to 12 significant digits (and -0 made 0)."""
    return float(f"{round(float(x), DECIMALS) + 0.0:.{SIGNIFICANT_DIGITS}g}")


def _vec(values: np.ndarray | tuple[float, ...]) -> list[float]:
    return [_num(v) for v in values]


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


def _rod(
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
        fromto=_vec((*start, *end)),
        size=[_num(radius), 0.0, 0.0],
        material=material,
        group=group,
    )


def _add_link_geoms(body: mujoco.MjsBody, robot: Robot, style: ArmStyle, i: int) -> None:
    """Geoms of link i in frame i: joint housing about Z_{i-1}, then the d and a bones."""
    link = robot.links[i]
    look = style.links[i]
    joint_pos, axis = _joint_in_link(robot, i)
    knee = joint_pos + link.d * axis  # where X_i meets Z_{i-1}
    housing_start = joint_pos + look.housing_from * axis
    housing_end = joint_pos + look.housing_to * axis
    material = "accent" if i in (0, 4) else "arm"
    _rod(body, CYLINDER, housing_start, housing_end, look.housing_radius, material)
    if look.bone_radius > 0 and abs(link.d) > 1e-9:
        _rod(body, CAPSULE, joint_pos, knee, look.bone_radius, "arm")
    if look.bone_radius > 0 and abs(link.a) > 1e-9:
        _rod(body, CAPSULE, knee, np.zeros(3), look.bone_radius, "arm")


def _add_hand(body: mujoco.MjsBody, markers: tuple[tuple[float, float, float], ...]) -> None:
    """Gripper, marker stalks, ``markers`` (frame 6, m) and the wrist camera, in frame 6."""
    for pos, size, material in (
        ((0, 0, 0.02), (0.035, 0.05, 0.012), "accent"),
        ((0, 0.028, 0.06), (0.012, 0.007, 0.03), "steel"),
        ((0, -0.028, 0.06), (0.012, 0.007, 0.03), "steel"),
    ):
        body.add_geom(type=BOX, pos=pos, size=size, material=material)
    _rod(body, CYLINDER, (0, 0, 0.03), (0, 0, 0.1), 0.008, "steel")
    body.add_geom(type=BOX, pos=[0, 0, 0.108], size=[0.02, 0.02, 0.012], material="accent")
    for i, pos in enumerate(markers):
        start = (0.0, 0.0, pos[2]) if i < 3 else (pos[0], 0.0, markers[0][2])
        _rod(body, CYLINDER, start, pos, 0.005, "steel")
        body.add_site(
            name=f"marker{i}",
            pos=_vec(pos),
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


def _add_fixed_camera(spec: mujoco.MjSpec, name: str, eye: np.ndarray, target: np.ndarray) -> None:
    camera = spec.worldbody.add_camera(name=name, pos=_vec(eye), fovy=FIXED_CAMERA_FOVY_DEG)
    camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    camera.alt.xyaxes = _vec(_look_at_xyaxes(eye, target))


def _add_settings(
    spec: mujoco.MjSpec, robot: Robot, style: ArmStyle, pose_observable: bool
) -> None:
    """Model name, provenance comment, compiler, physics and rendering options."""
    spec.modelname = robot.name + (POSE_SUFFIX if pose_observable else "")
    variant = (
        "\n     Pose-observable variant: a wider marker frame, the fixed camera at "
        f"{POSE_CAMERA_DISTANCE:g} of its distance."
        if pose_observable
        else ""
    )
    spec.comment = (
        f" {robot.title}: generated by pkm_gym.mjcf_builder from its DH table and style.\n"
        f"     Do not edit; regenerate.\n     Kinematics: {robot.source}\n"
        f"     Model: {style.notes}{variant} "
    )
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.stat.extent = 2.0
    spec.stat.center = [0.0, 0.0, _num(robot.base_in_world[2, 3])]
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1440
    spec.visual.quality.shadowsize = 2048
    spec.visual.quality.offsamples = 4
    spec.visual.map.znear = 0.01
    spec.visual.map.zfar = 15.0
    spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
    spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
    # Nothing collides: the arm is position- or kinematically driven.
    spec.default.geom.contype = 0
    spec.default.geom.conaffinity = 0
    spec.default.geom.group = GROUP_ARM


def _add_assets(spec: mujoco.MjSpec, style: ArmStyle) -> None:
    """Floor and sky textures, and the materials of the arm, the board and the markers."""
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        width=512,
        height=512,
        rgb1=[0.42, 0.43, 0.45],
        rgb2=[0.36, 0.37, 0.39],
    )
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        width=256,
        height=1536,
        rgb1=[0.55, 0.6, 0.66],
        rgb2=[0.12, 0.13, 0.16],
    )
    floor = spec.add_material(name="floor", texrepeat=[8, 8], reflectance=0.0)
    textures = list(floor.textures)
    textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    floor.textures = textures
    spec.add_material(name="arm", rgba=_vec(style.arm_rgba), specular=0.3)
    spec.add_material(name="accent", rgba=_vec(style.accent_rgba), specular=0.2)
    spec.add_material(name="steel", rgba=[0.55, 0.56, 0.58, 1.0], specular=0.5)
    spec.add_material(name="board", rgba=[0.93, 0.93, 0.93, 1.0], specular=0.0)
    for marker in MARKERS:
        spec.add_material(
            name=f"mark_{marker.colour}",
            rgba=[*marker.mjcf_rgb, 1.0],
            emission=1.0,
            specular=0.0,
            shininess=0.0,
        )


def fixed_camera_eye(style: ArmStyle, pose_observable: bool = False) -> np.ndarray:
    """Where the fixed camera is (world, m): the style's eye, or in the pose-observable
    variant ``POSE_CAMERA_DISTANCE`` of the way from the style's target to it."""
    eye, target = np.array(style.fixed_camera_eye), np.array(style.fixed_camera_target)
    return target + POSE_CAMERA_DISTANCE * (eye - target) if pose_observable else eye


def _add_scene(spec: mujoco.MjSpec, robot: Robot, style: ArmStyle, pose_observable: bool) -> None:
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
            fromto=[0, 0, 0, 0, 0, _num(top)],
            size=[_num(radius), 0, 0],
            material="accent",
            group=GROUP_SCENE,
        )
    eye = np.array(style.fixed_camera_eye)
    target = np.array(style.fixed_camera_target)
    _add_fixed_camera(spec, "fixed_cam", fixed_camera_eye(style, pose_observable), target)
    _add_fixed_camera(spec, "scene_cam", _scene_camera_eye(eye, target), target)
    board = world.add_body(name="landmark_board", pos=_vec(style.board_centre))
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
            _rod(board, CYLINDER, (pos[0], pos[1], 0.006), lifted, 0.004, "steel", GROUP_LANDMARKS)
        board.add_site(
            name=f"landmark{i}",
            pos=_vec(lifted),
            size=[LANDMARK_RADIUS, 0.005, 0.005],
            material=f"mark_{MARKER_COLOURS[i]}",
            group=GROUP_LANDMARKS,
        )
    base = robot.base_in_world
    far = base[:3, :3] @ np.array([0.0, FAR_LANDMARK_DISTANCE, 0.0]) + base[:3, 3]
    world.add_site(
        name="landmark_far",
        pos=_vec(far),
        size=[0.1, 0.005, 0.005],
        material="mark_red",
        group=GROUP_FAR_LANDMARK,
    )


def _add_arm(spec: mujoco.MjSpec, robot: Robot, style: ArmStyle, pose_observable: bool) -> None:
    """The base at DH frame 0, one body per DH frame with its hinge, the hand (with the
    variant's markers) on the last, and a position actuator per joint."""
    base = robot.base_in_world
    body = spec.worldbody.add_body(
        name="base", pos=_vec(base[:3, 3]), quat=_vec(_quat(base[:3, :3]))
    )
    _add_frame_site(body, "frame0")
    for i, link in enumerate(robot.links):
        a_zero = dh_transform(link.a, link.alpha, link.d, 0.0)
        body = body.add_body(
            name=f"link{i + 1}",
            pos=_vec(a_zero[:3, 3]),
            quat=_vec(_quat(a_zero[:3, :3])),
            gravcomp=1.0,
        )
        if style.inertials is not None:
            body.explicitinertial = True
            body.ipos = _vec(_link_centre(robot, i))
            body.mass = _num(style.inertials[i].mass)
            body.inertia = _vec(style.inertials[i].diag)
        joint_pos, axis = _joint_in_link(robot, i)
        body.add_joint(
            name=f"joint{i + 1}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            pos=_vec(joint_pos),
            axis=_vec(axis),
            range=[_num(link.q_min), _num(link.q_max)],
            armature=_num(style.armature[i]),
            damping=_num(style.damping[i]),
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
            ctrlrange=[_num(link.q_min), _num(link.q_max)],
        )
        actuator.set_to_position(kp=_num(style.kp[i]))


def build_spec(robot: Robot, style: ArmStyle, pose_observable: bool = False) -> mujoco.MjSpec:
    """The complete scene of ``robot`` modelled with ``style``: floor, lights, pedestal,
    arm, fixed, scene and wrist cameras, landmark board and the far landmark; with
    ``pose_observable``, the variant's marker frame and fixed camera."""
    spec = mujoco.MjSpec()
    _add_settings(spec, robot, style, pose_observable)
    _add_assets(spec, style)
    _add_scene(spec, robot, style, pose_observable)
    _add_arm(spec, robot, style, pose_observable)
    return spec


def compile_model(robot: Robot, style: ArmStyle, pose_observable: bool = False) -> mujoco.MjModel:
    """The compiled scene of ``robot`` modelled with ``style`` (or its pose-observable
    variant), built in memory."""
    return build_spec(robot, style, pose_observable).compile()


def model_file_name(robot_name: str, pose_observable: bool = False) -> str:
    """``<robot>.xml``, or ``<robot>_pose.xml`` for the pose-observable variant."""
    return f"{robot_name}{POSE_SUFFIX if pose_observable else ''}.xml"


def _mujoco_library() -> ctypes.CDLL:
    """The MuJoCo shared library that the ``mujoco`` package loaded."""
    folder = Path(mujoco.__file__).parent
    for pattern in ("libmujoco.so.*", "libmujoco.*.dylib", "mujoco.dll"):
        for path in sorted(folder.glob(pattern)):
            return ctypes.CDLL(str(path))
    raise FileNotFoundError(f"no MuJoCo library in {folder}")


@contextmanager
def _xml_digits(digits: int) -> Iterator[None]:
    """Have MuJoCo write XML numbers with ``digits`` significant digits, not its 6.
    MuJoCo has no public setting for this; it exports ``_mjPRIVATE__set_xml_precision``
    (what its own tests use for lossless round trips), set here for this thread."""
    library = _mujoco_library()
    library._mjPRIVATE__get_xml_precision.restype = ctypes.c_int
    previous = library._mjPRIVATE__get_xml_precision()
    library._mjPRIVATE__set_xml_precision(ctypes.c_int(digits))
    try:
        yield
    finally:
        library._mjPRIVATE__set_xml_precision(ctypes.c_int(previous))


def build_mjcf(robot: Robot, style: ArmStyle, pose_observable: bool = False) -> str:
    """The scene of ``robot`` (or its pose-observable variant) as MJCF text
    (``MjSpec.to_xml``, ``XML_DIGITS`` digits)."""
    with _xml_digits(XML_DIGITS):
        return build_spec(robot, style, pose_observable).to_xml()


def write_models(directory: Path) -> list[Path]:
    """Write ``<robot>.xml`` and ``<robot>_pose.xml`` for every robot into ``directory``;
    returns the paths."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, robot in ROBOTS.items():
        for pose_observable in (False, True):
            path = directory / model_file_name(name, pose_observable)
            path.write_text(build_mjcf(robot, STYLES[name], pose_observable))
            paths.append(path)
    return paths


def main() -> None:
    """Regenerate the committed models: ``python -m pkm_gym.mjcf_builder [DIR]``."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("directory", nargs="?", type=Path, default=SOURCE_MJCF_DIR)
    args = parser.parse_args()
    for path in write_models(args.directory):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
