"""The MuJoCo models: the committed MJCF of a shipped robot (in an installed wheel or a
source checkout), or a registered robot's scene compiled in memory from its DH table
and style."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import mujoco

from pkm_gym.mjcf_builder import SOURCE_MJCF_DIR, compile_model
from pkm_gym.robots import get_robot, get_style


def mjcf_dir() -> Path:
    """The folder holding ``<robot>.xml``: the packaged copy first, else the checkout's."""
    packaged = Path(str(resources.files("pkm_gym") / "_assets" / "mjcf"))
    if packaged.is_dir():
        return packaged
    if SOURCE_MJCF_DIR.is_dir():
        return SOURCE_MJCF_DIR
    raise FileNotFoundError(
        f"MJCF assets not found in {packaged} nor in {SOURCE_MJCF_DIR}; reinstall pkm-gym"
    )


def model_path(robot_name: str) -> Path:
    """Path of the committed MJCF scene of ``robot_name`` (ValueError for an unknown
    robot); the file exists for the shipped robots only."""
    robot = get_robot(robot_name)
    return mjcf_dir() / f"{robot.name}.xml"


def load_model(robot_name: str) -> mujoco.MjModel:
    """The compiled MuJoCo model of ``robot_name``: from its committed MJCF where there
    is one, else built in memory (``pkm_gym.mjcf_builder.compile_model``)."""
    path = model_path(robot_name)
    if path.is_file():
        return mujoco.MjModel.from_xml_path(str(path))
    return compile_model(get_robot(robot_name), get_style(robot_name))
