"""Configurations given to a task (an env's ``q_init`` and ``q_goal`` reset options),
checked before use: joint angles (rad) in rows of equal length, real and finite, the
held joints where the task holds them, within the limits, every feature in view."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from pkm_gym.sensor import Sensor
from pkm_gym.tasks.sight import pose
from pkm_gym.tasks.spec import TaskSpec


def joint_rows(q: Any, name: str) -> np.ndarray:
    """``np.asarray(q)``; a ragged sequence (rows of unequal length), which numpy cannot
    make an array of, is a ValueError naming ``name``."""
    try:
        return np.asarray(q)
    except ValueError:
        raise ValueError(f"{name} must be joint angles (rad) in rows of equal length") from None


def given_configuration(
    spec: TaskSpec, sensor: Sensor, scratch: mujoco.MjData, name: str, q: Any
) -> np.ndarray:
    """A given ``q_init``/``q_goal`` (the controlled joints, or all joints; rad) as all
    joints, checked on the ``scratch`` data: real numbers, finite, the held joints where
    the task holds them, within the limits, every feature in front of the camera and
    inside the image. ValueError naming ``name`` otherwise."""
    q = joint_rows(q, name)
    if q.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be real numbers (rad), got dtype {q.dtype}")
    q = q.astype(float)
    held_q = np.array(spec.held_q)
    active = list(spec.active)
    if q.shape == (spec.n_joints,):
        full = held_q.copy()
        full[active] = q
        q = full
    if q.shape != held_q.shape or not np.all(np.isfinite(q)):
        raise ValueError(f"{name} must be {spec.n_joints} (or {len(held_q)}) finite joint angles")
    held = np.setdiff1d(np.arange(len(q)), active)
    if not np.allclose(q[held], held_q[held], rtol=0.0, atol=1e-12):
        raise ValueError(
            f"{name}: joints {held.tolist()} are held at {held_q[held].tolist()} rad in this "
            "task; give the controlled joints only"
        )
    if np.any(q < np.array(spec.q_low) - 1e-12) or np.any(q > np.array(spec.q_high) + 1e-12):
        raise ValueError(f"{name} is outside the joint limits")
    pose(sensor.model, scratch, q)
    pixels, depths = sensor.project_reference(scratch)
    if not np.all(sensor.in_image(pixels, depths, 0.0)):
        raise ValueError(f"{name}: some features are behind the camera or outside the image")
    return q
