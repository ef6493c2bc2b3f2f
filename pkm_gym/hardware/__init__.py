"""The hardware boundary: a joint-space arm and a feature source as protocols, and the
limits enforced between them and any controller. ``simulated`` implements both protocols
from the MuJoCo scene (rendered frames through the detector), ``sources`` from a camera, a
video file or an image folder, ``dry_run`` an arm that only logs commands, ``ur_rtde`` a
Universal Robots arm through ur-rtde (the ``ur`` extra). The boundary imports nothing
above the envs.

The servo loop that runs a controller on them, and the ``pkm-gym servo`` session that logs
each episode as the harness does, live in the harness layer: ``pkm_gym.benchmarks.servo``.
``pkm_gym.hardware.servo`` and ``servo_spec`` stay importable from here, loaded from there
on first use. How to write a driver for a real arm, and how to run on a UR5e:
``docs/hardware.md``."""

from pkm_gym.hardware.dry_run import DryRunArm
from pkm_gym.hardware.guard import LimitedArm
from pkm_gym.hardware.protocols import ArmStoppedError, FeatureReading, FeatureSource, JointArm

__all__ = [
    "ArmStoppedError",
    "DryRunArm",
    "FeatureReading",
    "FeatureSource",
    "JointArm",
    "LimitedArm",
    "servo",
    "servo_spec",
]


#: Names of the harness layer's servo loop that this package forwards (``__getattr__``).
SERVO_LOOP = ("servo", "servo_spec")


def __getattr__(name: str):
    """``servo`` and ``servo_spec`` from ``pkm_gym.benchmarks.servo.loop``, imported on
    first use so that the boundary itself loads nothing above the envs."""
    if name in SERVO_LOOP:
        import importlib

        return getattr(importlib.import_module("pkm_gym.benchmarks.servo.loop"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
