"""A robot's whole scene as an ``MjSpec`` (settings, assets, world, arm), and compiled."""

from __future__ import annotations

import mujoco

from pkm_gym.kinematics import Robot
from pkm_gym.mjcf_builder.arm import add_arm
from pkm_gym.mjcf_builder.scene import add_scene
from pkm_gym.mjcf_builder.settings import add_assets, add_settings
from pkm_gym.robots.style import ArmStyle


def build_spec(robot: Robot, style: ArmStyle, pose_observable: bool = False) -> mujoco.MjSpec:
    """The complete scene of ``robot`` modelled with ``style``: floor, lights, pedestal,
    arm, fixed, scene and wrist cameras, landmark board and the far landmark; with
    ``pose_observable``, the variant's marker frame and fixed camera."""
    spec = mujoco.MjSpec()
    add_settings(spec, robot, style, pose_observable)
    add_assets(spec, style)
    add_scene(spec, robot, style, pose_observable)
    add_arm(spec, robot, style, pose_observable)
    return spec


def compile_model(robot: Robot, style: ArmStyle, pose_observable: bool = False) -> mujoco.MjModel:
    """The compiled scene of ``robot`` modelled with ``style`` (or its pose-observable
    variant), built in memory."""
    return build_spec(robot, style, pose_observable).compile()
