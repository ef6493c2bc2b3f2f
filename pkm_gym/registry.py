"""The one vocabulary of pkm-gym: views (eye-to-hand, eye-in-hand), markers and env ids.

Everything that names a view, a marker colour or an env id reads it from here: the MJCF
generator, the detector, the overlays, the suites, perf, the figures and the tests.
Robots live in ``pkm_gym.robots``; an env id is ``pkm_gym/<Robot.title_id><View.title>-v0``.
"""

from __future__ import annotations

from dataclasses import dataclass

from pkm_gym.robots import ROBOTS, Robot
from pkm_gym.robots.style import ArmStyle

NAMESPACE = "pkm_gym"
VERSION = "v0"
MAX_EPISODE_STEPS = 200
VECTOR_ENTRY_POINT = "pkm_gym.envs.vector.vector_env:PKMVectorEnv"


@dataclass(frozen=True)
class View:
    """A camera configuration: its name in env kwargs, its title in env ids, the MJCF
    camera that renders it, and the sites whose image points are its features."""

    name: str
    title: str
    mjcf_camera: str
    description: str


EYE_TO_HAND = View("eye_to_hand", "EyeToHand", "fixed_cam", "a fixed camera sees hand markers")
EYE_IN_HAND = View("eye_in_hand", "EyeInHand", "wrist_cam", "a wrist camera sees landmarks")
VIEWS: dict[str, View] = {view.name: view for view in (EYE_TO_HAND, EYE_IN_HAND)}
#: The MJCF camera that films videos from the side (not a task camera).
SCENE_CAMERA = "scene_cam"


@dataclass(frozen=True)
class Marker:
    """One coloured marker (on the hand) or landmark (in the scene): its colour name, its
    MJCF colour (0/1 channels so lighting keeps its hue), its OpenCV hue (0..180) for
    detection, and the RGB colour overlays draw it with."""

    colour: str
    mjcf_rgb: tuple[float, float, float]
    hue: int
    draw_rgb: tuple[int, int, int]


#: Marker i (and landmark i) has colour ``MARKERS[i]``.
MARKERS: tuple[Marker, ...] = (
    Marker("red", (1.0, 0.0, 0.0), 0, (255, 60, 60)),
    Marker("green", (0.0, 1.0, 0.0), 60, (60, 220, 60)),
    Marker("blue", (0.0, 0.0, 1.0), 120, (80, 120, 255)),
    Marker("yellow", (1.0, 1.0, 0.0), 30, (255, 230, 0)),
)
MARKER_COLOURS: tuple[str, ...] = tuple(marker.colour for marker in MARKERS)


def marker(colour: str) -> Marker:
    """The marker of that colour; ValueError naming the known colours otherwise."""
    for candidate in MARKERS:
        if candidate.colour == colour:
            return candidate
    raise ValueError(f"unknown marker colour {colour!r}; known: {list(MARKER_COLOURS)}")


def get_view(name: str) -> View:
    """The view called ``name``; ValueError naming the known ones otherwise."""
    if name not in VIEWS:
        raise ValueError(f"camera={name!r} is not valid; choose from {list(VIEWS)}")
    return VIEWS[name]


def env_id(robot: Robot, view: View, variant: str = "") -> str:
    """``pkm_gym/<Robot><View or variant>-v0``, e.g. ``pkm_gym/Puma560EyeToHand-v0``."""
    return f"{NAMESPACE}/{robot.title_id}{variant or view.title}-{VERSION}"


def robot_view_ids() -> dict[str, tuple[str, str]]:
    """Every robot x view env id -> (robot name, view name), robots in registry order."""
    return {
        env_id(robot, view): (robot.name, view.name)
        for robot in ROBOTS.values()
        for view in VIEWS.values()
    }


def _register_once(new_id: str, kwargs: dict[str, object]) -> str:
    """Register ``new_id`` (the single and the vector env, made with ``kwargs``) with
    Gymnasium unless it already is; returns the id."""
    import gymnasium as gym

    if new_id not in gym.registry:
        gym.register(
            id=new_id,
            entry_point="pkm_gym.envs:PKMEnv",
            vector_entry_point=VECTOR_ENTRY_POINT,
            kwargs=kwargs,
            max_episode_steps=MAX_EPISODE_STEPS,
        )
    return new_id


def register_envs(robot: Robot) -> tuple[str, ...]:
    """Register ``robot``'s env id for every view with Gymnasium (those not yet
    registered); returns all its ids, in view order."""
    return tuple(
        _register_once(env_id(robot, view), {"robot": robot.name, "camera": view.name})
        for view in VIEWS.values()
    )


def register_robot(robot: Robot, style: ArmStyle) -> tuple[str, ...]:
    """Make ``robot`` known with its model ``style`` (``pkm_gym.robots.register_robot``;
    its model is then built in memory) and register its env ids with Gymnasium, e.g.
    ``pkm_gym/<title_id>EyeToHand-v0``; returns the ids."""
    from pkm_gym.robots import register_robot as add_robot

    add_robot(robot, style)
    return register_envs(robot)


@dataclass(frozen=True)
class TaskVariant:
    """One of the report's examples registered as its own env id: ``pkm_gym/<robot
    title_id><title>-v0`` made with ``kwargs``."""

    title: str
    robot: str
    view: View
    kwargs: tuple[tuple[str, object], ...]
    description: str


REPORT_EXAMPLES: tuple[TaskVariant, ...] = (
    TaskVariant(
        "TwoDof",
        "puma560",
        EYE_TO_HAND,
        (("n_joints", 2), ("n_markers", 1), ("start_within_rad", None)),
        "the report's 2-DOF arm (Table 2.1) seen by the fixed camera, the hand origin the point",
    ),
    TaskVariant(
        "FarLandmark",
        "puma560",
        EYE_IN_HAND,
        (("n_joints", 2), ("n_markers", 1), ("landmarks", "far"), ("start_within_rad", None)),
        "the report's far landmark (section 2.2.3) seen from the wrist of the 2-DOF arm",
    ),
)


def _variant_id(variant: TaskVariant) -> str:
    return env_id(ROBOTS[variant.robot], variant.view, variant.title)


def register_report_examples() -> tuple[str, ...]:
    """Register each of ``REPORT_EXAMPLES`` with Gymnasium; returns their ids."""
    return tuple(
        _register_once(
            _variant_id(variant),
            {"robot": variant.robot, "camera": variant.view.name, **dict(variant.kwargs)},
        )
        for variant in REPORT_EXAMPLES
    )


def all_env_ids() -> tuple[str, ...]:
    """Every registered pkm-gym id: robot x view, then the report's examples."""
    return (*robot_view_ids(), *(_variant_id(variant) for variant in REPORT_EXAMPLES))
