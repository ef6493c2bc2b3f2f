"""The one vocabulary of pkm-gym: views (eye-to-hand, eye-in-hand), markers and env ids.

Everything that names a view, a marker colour or an env id reads it from here: the MJCF
generator, the detector, the overlays, the suites, perf, the figures and the tests.
Robots live in ``pkm_gym.robots``; an env id is ``pkm_gym/<Robot.title_id><View.title>-v0``.
"""

from __future__ import annotations

from dataclasses import dataclass

from pkm_gym.robots import ROBOTS, Robot

NAMESPACE = "pkm_gym"
VERSION = "v0"
MAX_EPISODE_STEPS = 200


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
