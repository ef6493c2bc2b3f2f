"""The arms pkm-gym knows, one module per arm (DH table with sources, ranges, style).

Adding an arm: write ``pkm_gym/robots/<name>.py`` and list it here, or, from your own
code, call ``register_robot`` (see ``docs/adding-a-robot.md``).
"""

from __future__ import annotations

from pkm_gym.kinematics import Robot
from pkm_gym.robots.js10 import JS10
from pkm_gym.robots.puma560 import PUMA560

__all__ = ["JS10", "PUMA560", "ROBOTS", "get_robot", "register_robot"]

ROBOTS: dict[str, Robot] = {robot.name: robot for robot in (PUMA560, JS10)}


def get_robot(name: str) -> Robot:
    """The robot called ``name``; ValueError naming the known ones otherwise."""
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}"
        ) from None


def register_robot(robot: Robot) -> None:
    """Make ``robot`` known by its name (ValueError if another robot has that name)."""
    existing = ROBOTS.get(robot.name)
    if existing is not None and existing is not robot:
        raise ValueError(f"a different robot is already registered as {robot.name!r}")
    ROBOTS[robot.name] = robot
