"""The hardware protocols implemented from a pkm-gym env's MuJoCo scene: an arm that
moves the model's joints, and a camera whose frames are rendered and passed through the
marker detector (never the model's projected features), so the path a real arm and
camera take is tested end to end; and a seeded task's start and goal frames as image
files, for ``pkm-gym servo --camera`` and ``--goal``."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

from pkm_gym.hardware.sources import MarkerFeatures, detect_goal, write_image
from pkm_gym.tasks import pose


class SimulatedArm:
    """The controlled joints of a pkm-gym env's model (``env.unwrapped``), moved
    kinematically in a ``MjData`` of its own; limits and ``max_step`` the env's, rad."""

    def __init__(self, env: gym.Env) -> None:
        base = env.unwrapped
        self.model, self.active = base.model, np.asarray(base.active)
        self.q_low = np.asarray(base.q_low, float)[self.active]
        self.q_high = np.asarray(base.q_high, float)[self.active]
        self.max_step = float(base.max_step)
        self.data = mujoco.MjData(self.model)
        self._moves_camera = base.sensor.moves_with_hand

    def place(self, q_all: np.ndarray) -> None:
        """Put every joint at ``q_all`` (rad, all joints)."""
        pose(self.model, self.data, q_all)

    def read_joints(self) -> np.ndarray:
        return self.data.qpos[self.active].copy()

    def move_joints(self, dq: np.ndarray) -> None:
        self.data.qpos[self.active] += np.asarray(dq, dtype=float)
        mujoco.mj_kinematics(self.model, self.data)
        if self._moves_camera:
            mujoco.mj_camlight(self.model, self.data)


class SimulatedScene:
    """A seeded task of a pkm-gym env as hardware: ``arm`` at the task's start,
    ``camera`` the task camera's rendered frames through the detector, ``goal_px`` (2k,)
    px the markers detected in the frame rendered at the goal configuration."""

    def __init__(self, env: gym.Env, seed: int) -> None:
        base = env.unwrapped
        env.reset(seed=seed)
        self.arm = SimulatedArm(env)
        n_points, colours = base.n_points, base.sensor.colours
        goal_frame = partial(base.camera_frame, at_goal=True)
        goal_camera = MarkerFeatures(goal_frame, n_points, base.image_size, colours)
        goal_reading = goal_camera.read()
        if not goal_reading.visible.all():
            raise ValueError(f"seed {seed}: the goal frame does not show every marker")
        self.goal_px = goal_reading.features_px
        self.arm.place(base.data.qpos)
        self.camera = MarkerFeatures(
            lambda: base.frames.feature_frame(self.arm.data), n_points, base.image_size, colours
        )


def write_task_frames(env: gym.Env, seed: int, goal: Path, start: Path | None = None) -> np.ndarray:
    """Write the task camera's clean frame (``camera_frame``) of ``env``'s task ``seed``
    at its goal to the image file ``goal`` and, given ``start``, at its start; the goal
    features (2k,) px detected in the goal frame, as ``pkm-gym servo --goal`` will
    detect them. ValueError, nothing written, where the goal frame misses a marker."""
    base = env.unwrapped
    env.reset(seed=seed)
    goal_frame = base.camera_frame(at_goal=True)
    goal_px = detect_goal(goal_frame, base.n_points)
    write_image(goal, goal_frame)
    if start is not None:
        write_image(start, base.camera_frame())
    return goal_px
