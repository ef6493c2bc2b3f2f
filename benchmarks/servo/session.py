"""``pkm-gym servo``: the servo loop on a camera (or a video, or an image folder) with a
dry-run arm or a real one (``ur_rtde``), showing the live features over each frame, or
on the simulated arm and camera of an env's seeded tasks; every episode streamed to
``episodes.jsonl``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from pkm_gym import controllers
from pkm_gym.hardware.dry_run import DryRunArm
from pkm_gym.hardware.protocols import FeatureReading, JointArm
from pkm_gym.hardware.simulated import SimulatedScene
from pkm_gym.hardware.sources import MarkerFeatures, detect_goal, open_frames, read_image
from pkm_gym.measurement import Measurement
from pkm_gym.overlay import draw_features
from pkm_gym.robots import get_robot

from ..harness.episode import make_measuring_controller
from ..harness.suites import Suite
from ..records import EPISODES, RecordWriter
from .loop import servo, servo_spec

#: Folder under ``--out`` that the overlaid frames go to where no window can open.
FRAMES = "frames"
WINDOW = "pkm-gym servo"


def has_display() -> bool:
    """Whether an OpenCV window can open: a display, and an OpenCV built with a GUI
    (``opencv-python-headless`` has none)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    return "GUI:                           NONE" not in cv2.getBuildInformation()


def overlay(m: Measurement, reading: FeatureReading, action: np.ndarray | None, step: int):
    """The frame with features (circles), goal (crosses), the error and the command."""
    frame = reading.frame
    if frame is None:
        return None
    canvas = draw_features(frame, m.features_px.reshape(-1, 2), m.goal_px.reshape(-1, 2))
    hidden = int((~m.visible).sum())
    text = f"step {step}" + (f", {hidden} hidden" if hidden else "")
    if action is not None:
        text += "  action " + " ".join(f"{a:+.2f}" for a in action)
    cv2.putText(canvas, text, (8, 38), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1)
    return canvas


class FrameViewer:
    """Shows each overlaid frame in a window where a display exists, else writes it to
    ``folder`` as ``step_NNNN.png``."""

    def __init__(self, folder: Path, window: bool) -> None:
        self.folder, self.window, self.step = folder, window, 0
        if not window:
            folder.mkdir(parents=True, exist_ok=True)

    def __call__(self, m: Measurement, reading: FeatureReading, action: np.ndarray | None):
        canvas = overlay(m, reading, action, self.step)
        self.step += 1
        if canvas is None:
            return
        bgr = cv2.cvtColor(canvas, cv2.COLOR_RGB2BGR)
        if self.window:
            cv2.imshow(WINDOW, bgr)
            cv2.waitKey(1)
        else:
            cv2.imwrite(str(self.folder / f"step_{self.step - 1:04d}.png"), bgr)


def clear_session(out: Path) -> None:
    """Remove what a previous session wrote into ``out`` (its ``episodes.jsonl`` and
    ``frames/step_*.png``), so that a session's folder holds that session only."""
    (out / EPISODES).unlink(missing_ok=True)
    for frame in (out / FRAMES).glob("step_*.png"):
        frame.unlink()


def dry_run_arm(robot: str, n_joints: int, q: np.ndarray | None, max_step: float):
    """A dry-run arm with ``robot``'s first ``n_joints`` joint limits (its DH table's
    ranges), at ``q`` (rad, as ``--q``'s degrees are parsed; default: mid-range)."""
    arm = get_robot(robot)
    if not 1 <= n_joints <= arm.n_joints:
        raise ValueError(f"--joints must be 1 to {arm.n_joints} for {robot}, got {n_joints}")
    low, high = arm.q_min[:n_joints], arm.q_max[:n_joints]
    q = (low + high) / 2 if q is None else np.asarray(q, dtype=float)
    if q.shape != low.shape:
        raise ValueError(f"--q needs {n_joints} angles (degrees), got {q.size}")
    return DryRunArm(q, low, high, max_step)


def camera_session(
    controller_spec: str,
    source: str,
    goal_image: Path,
    arm: JointArm,
    n_points: int,
    out: Path,
    steps: int,
    success_px: float,
    window: bool,
) -> dict[str, Any]:
    """One episode of ``controller_spec`` on the frames of ``source`` towards the markers
    of ``goal_image`` with ``arm`` (a dry run, or a real arm's driver); the record is
    written to ``out/episodes.jsonl`` and the frames to ``out/frames`` (what a previous
    session left there removed)."""
    goal_frame = read_image(goal_image)
    goal = detect_goal(goal_frame, n_points)
    frames = open_frames(source, (goal_frame.shape[1], goal_frame.shape[0]))
    first = next(frames, None)
    if first is None:
        raise ValueError(f"{source!r} gave no frame")
    height, width = first.shape[:2]

    def chained():
        yield first
        yield from frames

    camera = MarkerFeatures(chained(), n_points, (width, height))
    controller = controllers.make(controller_spec, servo_spec(arm, camera))
    out.mkdir(parents=True, exist_ok=True)
    clear_session(out)
    viewer = FrameViewer(out / FRAMES, window)
    record = servo(
        controller, arm, camera, goal, budget=steps, success_px=success_px, on_step=viewer
    )
    record = {
        "env": None,
        "env_kwargs": {},
        "suite": f"camera {source}",
        "controller": controller_spec,
        "seed": 0,
    } | record
    with RecordWriter(out / EPISODES) as writer:
        writer.append(record)
    return record


def simulated_session(
    suite: Suite,
    controller_spec: str,
    out: Path,
    steps: int,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """``controller_spec`` through the simulated hardware path (``SimulatedScene``) on
    each seed of ``suite``'s env; records streamed to ``out/episodes.jsonl`` (what a
    previous session left in ``out`` removed)."""
    env = suite.make_env()
    records = []
    out.mkdir(parents=True, exist_ok=True)
    clear_session(out)
    with RecordWriter(out / EPISODES) as writer:
        for seed in tqdm(suite.seeds, desc="servo", disable=not progress):
            scene = SimulatedScene(env, seed)
            hardware_spec = servo_spec(scene.arm, scene.camera)
            controller = make_measuring_controller(controller_spec, hardware_spec, lambda: env)
            record = servo(
                controller,
                scene.arm,
                scene.camera,
                scene.goal_px,
                budget=steps,
                success_px=env.unwrapped.success_px,
            )
            record = {
                "env": suite.env_id,
                "env_kwargs": suite.env_kwargs,
                "suite": f"{suite.name} (hardware path)",
                "controller": controller_spec,
                "seed": seed,
            } | record
            writer.append(record)
            records.append(record)
    env.close()
    return records
