"""Shared fixtures: compiled models, and seeded random configurations within limits."""

from __future__ import annotations

import numpy as np
import pytest

import pkm_gym  # noqa: F401  (first: sets the headless GL default before mujoco loads)
from pkm_gym.assets import load_model
from pkm_gym.kinematics import Robot
from pkm_gym.robots import ROBOTS

ROBOT_NAMES = sorted(ROBOTS)


@pytest.fixture(params=ROBOT_NAMES)
def robot(request: pytest.FixtureRequest) -> Robot:
    return ROBOTS[request.param]


@pytest.fixture
def model_and_data(robot: Robot) -> tuple:
    import mujoco

    model = load_model(robot.name)
    return model, mujoco.MjData(model)


def random_configurations(robot: Robot, count: int, seed: int) -> np.ndarray:
    """``count`` configurations (rad) uniform within the joint limits."""
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.q_min, robot.q_max, size=(count, robot.n_joints))


def decode_video(path) -> tuple[list[np.ndarray], str]:
    """All frames (BGR) of a video file, read back with OpenCV, and its four-character
    codec code."""
    import cv2

    capture = cv2.VideoCapture(str(path))
    assert capture.isOpened()
    codec = int(capture.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode()
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames, codec
