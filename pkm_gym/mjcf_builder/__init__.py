"""Build the MuJoCo scene of each arm with ``mujoco.MjSpec`` from its DH table and style.

Body i carries DH frame i: its pose in body i-1 is ``A_{i-1,i}(0)`` and its hinge turns
about ``Z_{i-1}`` through ``O_{i-1}`` (both written in frame i), so MuJoCo's qpos is the
DH joint variable, with no offset and the same sign. ``compile_model`` compiles a
robot's scene in memory; ``python -m pkm_gym.mjcf_builder`` rewrites ``assets/mjcf``
from ``MjSpec.to_xml``, and a test fails whenever the committed files differ from it.
Each robot has two scenes: ``<robot>.xml`` and the pose-observable variant
``<robot>_pose.xml`` (env option ``pose_observable``: a wider marker frame and a nearer
fixed camera; ``build_spec(..., pose_observable=True)``).

The parts: ``dimensions`` (where things are, the geom groups), ``elements`` (rounded
numbers, quaternions, rods), ``settings`` (options and materials), ``scene`` (the world
and its cameras), ``arm`` (the bodies of the DH frames, the hand), ``build`` (the spec)
and ``files`` (MJCF text and the committed files).
"""

from pkm_gym.mjcf_builder.build import build_spec, compile_model
from pkm_gym.mjcf_builder.dimensions import (
    FAR_LANDMARK_DISTANCE,
    FIXED_CAMERA_FOVY_DEG,
    GROUP_ARM,
    GROUP_FAR_LANDMARK,
    GROUP_FRAMES,
    GROUP_LANDMARKS,
    GROUP_MARKERS,
    GROUP_SCENE,
    LANDMARK_RADIUS,
    LANDMARKS_ON_BOARD,
    MARKER_RADIUS,
    MARKERS_IN_HAND,
    POSE_CAMERA_DISTANCE,
    POSE_MARKERS_IN_HAND,
    POSE_SUFFIX,
    SCENE_CAMERA_DISTANCE,
    SCENE_CAMERA_TURN_DEG,
    WRIST_CAMERA_FOVY_DEG,
    WRIST_CAMERA_POS,
)
from pkm_gym.mjcf_builder.elements import BOX, CAPSULE, CYLINDER, DECIMALS, SIGNIFICANT_DIGITS
from pkm_gym.mjcf_builder.files import (
    SOURCE_MJCF_DIR,
    XML_DIGITS,
    build_mjcf,
    main,
    model_file_name,
    write_models,
)
from pkm_gym.mjcf_builder.scene import fixed_camera_eye

__all__ = [
    "BOX",
    "CAPSULE",
    "CYLINDER",
    "DECIMALS",
    "FAR_LANDMARK_DISTANCE",
    "FIXED_CAMERA_FOVY_DEG",
    "GROUP_ARM",
    "GROUP_FAR_LANDMARK",
    "GROUP_FRAMES",
    "GROUP_LANDMARKS",
    "GROUP_MARKERS",
    "GROUP_SCENE",
    "LANDMARKS_ON_BOARD",
    "LANDMARK_RADIUS",
    "MARKERS_IN_HAND",
    "MARKER_RADIUS",
    "POSE_CAMERA_DISTANCE",
    "POSE_MARKERS_IN_HAND",
    "POSE_SUFFIX",
    "SCENE_CAMERA_DISTANCE",
    "SCENE_CAMERA_TURN_DEG",
    "SIGNIFICANT_DIGITS",
    "SOURCE_MJCF_DIR",
    "WRIST_CAMERA_FOVY_DEG",
    "WRIST_CAMERA_POS",
    "XML_DIGITS",
    "build_mjcf",
    "build_spec",
    "compile_model",
    "fixed_camera_eye",
    "main",
    "model_file_name",
    "write_models",
]
