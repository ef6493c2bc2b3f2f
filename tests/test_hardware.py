"""The hardware boundary: limits enforced whatever a controller outputs, the servo loop
on the simulated arm and camera (rendered frames through the detector) solving the env's
tasks, frames from an image folder, and hardware records that replay and report."""

from __future__ import annotations

import re
import struct
import zlib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym import controllers
from pkm_gym.benchmarks.analysis.report import summarise
from pkm_gym.benchmarks.harness.episode import run_episode
from pkm_gym.benchmarks.harness.replay import replay_record
from pkm_gym.hardware import DryRunArm, FeatureSource, JointArm, LimitedArm, servo, servo_spec
from pkm_gym.hardware.simulated import SimulatedScene, write_task_frames
from pkm_gym.hardware.sources import (
    MAX_FRAME_PIXELS,
    MarkerFeatures,
    detect_goal,
    folder_frames,
    open_frames,
    read_image,
    write_image,
)

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
IMAGE_TASKS = {"n_joints": 3, "start_within_rad": 1.0, "features": "image"}


def test_no_command_past_a_limit_or_over_max_step_reaches_the_arm() -> None:
    low, high = np.array([-1.0, -0.5, 0.0]), np.array([1.0, 0.5, 2.0])
    arm = DryRunArm([0.99, -0.49, 1.0], low, high, max_step=0.05, follow=True)
    assert isinstance(arm, JointArm)
    limited = LimitedArm(arm)
    rng = np.random.default_rng(0)
    wild = [np.array([np.nan, 0, 0]), np.array([np.inf, -np.inf, 1e300])]
    for action in wild + [rng.normal(0, 50, 3) for _ in range(300)]:
        limited.command(action)
        assert np.all(arm.q >= low) and np.all(arm.q <= high)
    moves = np.array(arm.commands)
    assert np.max(np.abs(moves)) <= 0.05 + 1e-15
    assert limited.refusals == 2 and not np.any(moves[0]) and limited.clipped > 0
    for _ in range(100):  # pushed on: every joint stops at its upper limit
        limited.command(np.full(3, 7.0))
    np.testing.assert_allclose(arm.q, high, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="action for 3 joints"):
        limited.command(np.zeros(2))


def _simulated(env: gym.Env, seed: int, name: str = "pkm") -> tuple[dict, SimulatedScene]:
    scene = SimulatedScene(env, seed)
    assert isinstance(scene.camera, FeatureSource)
    controller = controllers.make(name, servo_spec(scene.arm, scene.camera))
    record = servo(controller, scene.arm, scene.camera, scene.goal_px)
    return {
        "env": ENV_ID,
        "env_kwargs": IMAGE_TASKS,
        "suite": "hw",
        "controller": name,
        "seed": seed,
    } | record, scene


def test_the_simulated_hardware_path_solves_the_tasks_the_env_solves() -> None:
    env = gym.make(ENV_ID, **IMAGE_TASKS)
    hardware, direct = [], []
    for seed in range(4):
        record, scene = _simulated(env, seed)
        goal = scene.goal_px.copy()
        direct.append(run_episode(env, controllers.make("pkm", env), seed, log_steps=False))
        np.testing.assert_allclose(goal, env.unwrapped.goal_px, atol=1e-9)  # same detector
        hardware.append(record)
        assert record["steps"]["actions"] and record["refused_commands"] == 0
    env.close()
    assert [r["success"] for r in hardware] == [r["success"] for r in direct]
    assert sum(r["success"] for r in hardware) >= 3
    for ours, theirs in zip(hardware, direct, strict=True):
        if ours["success"]:
            assert abs(ours["iterations"] - theirs["iterations"]) <= 5
    (row,) = summarise(hardware)  # the report reads hardware records
    assert row["episodes"] == 4
    assert all(replay_record(record).same for record in hardware)


def test_frames_from_an_image_folder_give_the_features_of_the_frames(tmp_path) -> None:
    import cv2

    env = gym.make(ENV_ID, **IMAGE_TASKS)
    scene = SimulatedScene(env, 1)
    frames = []
    for index in range(4):
        reading = scene.camera.read()
        frames.append(reading)
        bgr = cv2.cvtColor(reading.frame, cv2.COLOR_RGB2BGR)
        cv2.imwrite(str(tmp_path / f"frame_{index:03d}.png"), bgr)
        scene.arm.move_joints(np.full(3, 0.03))
    env.close()
    source = MarkerFeatures(folder_frames(tmp_path), 4, (640, 480))
    for expected in frames:
        reading = source.read()
        np.testing.assert_array_equal(reading.features_px, expected.features_px)
    with pytest.raises(EOFError):
        source.read()
    first = cv2.imread(str(tmp_path / "frame_000.png"))[..., ::-1]
    np.testing.assert_array_equal(detect_goal(first, 4), frames[0].features_px)
    with pytest.raises(ValueError, match="does not show the markers"):
        detect_goal(np.zeros_like(first), 4)


def test_the_loop_refuses_a_controller_for_another_arm_and_a_blind_start() -> None:
    env = gym.make(ENV_ID, **IMAGE_TASKS)
    scene = SimulatedScene(env, 0)
    other = controllers.make("pkm", gym.make(ENV_ID, n_joints=6, start_within_rad=1.0))
    with pytest.raises(ValueError, match="another arm or camera"):
        servo(other, scene.arm, scene.camera, scene.goal_px)
    blind = MarkerFeatures(lambda: np.zeros((480, 640, 3), np.uint8), 4, (640, 480))
    controller = controllers.make("pkm", servo_spec(scene.arm, blind))
    with pytest.raises(ValueError, match="does not show every marker"):
        servo(controller, scene.arm, blind, scene.goal_px)
    env.close()


def test_camera_frame_is_the_observed_image_and_its_goal_frame_the_goal(tmp_path) -> None:
    env = gym.make(ENV_ID, **IMAGE_TASKS, image_obs=True, render_mode="rgb_array")
    obs, _ = env.reset(seed=2)
    base = env.unwrapped
    frame = base.camera_frame()
    np.testing.assert_array_equal(frame, obs["image"])  # what image_obs=True observes
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert np.any(env.render() != frame)  # render draws the ghost and the features
    (tmp_path / "frames").mkdir()
    goal, start = tmp_path / "goal.png", tmp_path / "frames" / "start.png"
    goal_px = write_task_frames(env, 2, goal, start)
    np.testing.assert_array_equal(read_image(start), frame)
    np.testing.assert_array_equal(read_image(goal), base.camera_frame(at_goal=True))
    np.testing.assert_array_equal(detect_goal(read_image(goal), 4), goal_px)
    np.testing.assert_allclose(goal_px, base.goal_px, atol=1e-9)  # the env's own goal
    env.close()


def _png_header(path: Path, width: int, height: int) -> Path:
    """A PNG file that declares ``width`` x ``height`` RGB pixels and holds almost none: what
    a reader that decodes before it checks the size would expand."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data)
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    idat = chunk(b"IDAT", zlib.compress(bytes(100)))
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + idat + chunk(b"IEND", b""))
    return path


@pytest.mark.parametrize(
    ("width", "height", "message"),
    [
        (7000, 7000, "a 7000x7000 frame is over MAX_FRAME_PIXELS (36000000 pixels)"),
        (16000, 16000, "the image is over MAX_FRAME_PIXELS (36000000 pixels)"),
        (40000, 30000, "the image is over MAX_FRAME_PIXELS (36000000 pixels)"),
    ],
)
def test_an_image_over_the_pixel_limit_is_refused_from_its_header(
    tmp_path, width, height, message
) -> None:
    assert width * height > MAX_FRAME_PIXELS
    path = _png_header(tmp_path / "big.png", width, height)
    with pytest.raises(ValueError, match=re.escape(f"{path}: {message}")):
        read_image(path)
    with pytest.raises(ValueError, match=re.escape(message)):
        next(open_frames(str(tmp_path)))
    (tmp_path / "not_an_image.png").write_bytes(b"not a PNG")
    with pytest.raises(ValueError, match="cannot read an image from .*not_an_image.png"):
        read_image(tmp_path / "not_an_image.png")


def test_frames_of_another_size_than_the_goal_are_refused(tmp_path) -> None:
    import cv2

    small = np.zeros((240, 320, 3), np.uint8)
    (tmp_path / "frames").mkdir()
    write_image(tmp_path / "frames" / "a.png", small)
    frames = open_frames(str(tmp_path / "frames"), goal=(640, 480))
    message = "a 320x240 frame, but the goal image is 640x480"
    with pytest.raises(ValueError, match=re.escape(f"{tmp_path / 'frames' / 'a.png'}: {message}")):
        next(frames)
    np.testing.assert_array_equal(next(open_frames(str(tmp_path / "frames"), (320, 240))), small)
    video = tmp_path / "small.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10, (320, 240))
    for _ in range(3):
        writer.write(small)
    writer.release()
    with pytest.raises(ValueError, match=re.escape(f"'{video}': {message}")):
        next(open_frames(str(video), goal=(640, 480)))
    assert len(list(open_frames(str(video), goal=(320, 240)))) == 3
