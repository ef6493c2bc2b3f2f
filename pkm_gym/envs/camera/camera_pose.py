"""A MuJoCo camera's calibration as data (pose in its parent body, field of view), and
the calibration error that separates the true camera from the nominal one."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True, eq=False)
class CameraPose:
    """A camera's pose in its parent body's frame (the world for the fixed camera, the
    hand for the wrist camera): position ``pos`` (m), unit quaternion ``quat`` (w, x, y,
    z) of MuJoCo's camera frame (x right, y up, looking along -z), and the vertical field
    of view ``fovy_deg`` (deg), which with the image height gives the focal length.

    Two poses are equal when every field is (the arrays element by element): one bool,
    as ``gymnasium.utils.env_checker.data_equivalence`` needs of the env's info. The
    generated dataclass ``__eq__`` compares the fields as tuples, which asks numpy for
    one truth value of an array and fails. A pose, not plain arrays, because controllers
    take one (``controllers.ibvs_calibrated``); like any value holding arrays, it is not
    hashable."""

    pos: np.ndarray
    quat: np.ndarray
    fovy_deg: float

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraPose):
            return NotImplemented
        return (
            np.array_equal(self.pos, other.pos)
            and np.array_equal(self.quat, other.quat)
            and self.fovy_deg == other.fovy_deg
        )

    @classmethod
    def from_model(cls, model: mujoco.MjModel, cam_id: int) -> CameraPose:
        """The pose ``model`` gives camera ``cam_id`` now."""
        return cls(
            model.cam_pos[cam_id].copy(),
            model.cam_quat[cam_id].copy(),
            float(model.cam_fovy[cam_id]),
        )

    def apply(self, model: mujoco.MjModel, cam_id: int) -> None:
        """Give camera ``cam_id`` of ``model`` this pose and field of view."""
        model.cam_pos[cam_id] = self.pos
        model.cam_quat[cam_id] = self.quat
        model.cam_fovy[cam_id] = self.fovy_deg


def turned(quat: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``quat`` turned by ``angle`` rad about the unit ``axis`` (parent frame)."""
    turn, out = np.zeros(4), np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, axis, angle)
    mujoco.mju_mulQuat(out, turn, quat)
    return out


def scaled_fovy(fovy_deg: float, focal_factor: float) -> float:
    """The vertical field of view (deg) whose focal length is ``focal_factor`` times that
    of ``fovy_deg`` (f = h / (2 tan(fovy / 2)))."""
    half = np.arctan(np.tan(np.radians(fovy_deg) / 2.0) / focal_factor)
    return float(np.degrees(2.0 * half))


def _unit(rng: np.random.Generator) -> np.ndarray:
    vector = rng.normal(size=3)
    return vector / np.linalg.norm(vector)


def with_error(
    nominal: CameraPose,
    rng: np.random.Generator,
    error_m: float,
    error_deg: float,
    focal_error_pct: float,
) -> CameraPose:
    """The true camera of a nominal one miscalibrated by exactly these amounts, in
    directions drawn from ``rng``: its centre moved ``error_m`` m along a uniformly
    random direction, its frame turned ``error_deg`` deg about a uniformly random axis
    through the centre (parent frame), its focal length scaled by 1 + ``focal_error_pct``
    / 100 or 1 - that (equal odds). The same draws from ``rng`` whatever the amounts,
    so one seed gives the same directions at every error level."""
    direction, axis = _unit(rng), _unit(rng)
    sign = 1.0 if rng.random() < 0.5 else -1.0
    return CameraPose(
        nominal.pos + error_m * direction,
        turned(nominal.quat, axis, np.radians(error_deg)),
        scaled_fovy(nominal.fovy_deg, 1.0 + sign * focal_error_pct / 100.0),
    )
