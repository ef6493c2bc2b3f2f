"""The scenes as MJCF text and files: ``build_mjcf`` writes a spec with
``MjSpec.to_xml``, ``write_models`` the committed ``<robot>.xml`` and ``<robot>_pose.xml``
of every robot (``python -m pkm_gym.mjcf_builder [DIR]``)."""

from __future__ import annotations

import argparse
import ctypes
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import mujoco

from pkm_gym.kinematics import Robot
from pkm_gym.mjcf_builder.build import build_spec
from pkm_gym.mjcf_builder.dimensions import POSE_SUFFIX
from pkm_gym.robots import ROBOTS, STYLES
from pkm_gym.robots.style import ArmStyle

# The XML is written with 17 significant digits, a lossless round trip of float64: a
# model read from its file equals the one compiled in memory bit for bit (12 digits left
# the camera quaternions 4e-13 apart).
XML_DIGITS = 17
# The committed models in a source checkout; the wheel carries them as
# pkm_gym/_assets/mjcf (see pyproject.toml).
SOURCE_MJCF_DIR = Path(__file__).resolve().parents[2] / "assets" / "mjcf"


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
    parser = argparse.ArgumentParser(
        prog="python -m pkm_gym.mjcf_builder", description=main.__doc__
    )
    parser.add_argument("directory", nargs="?", type=Path, default=SOURCE_MJCF_DIR)
    args = parser.parse_args()
    for path in write_models(args.directory):
        print(f"wrote {path}")
