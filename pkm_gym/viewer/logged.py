"""A recorded episode stepped through as the viewer steps a live one: the measurements of
a bench record's step log (``benchmarks.step_log``), one a step, with the same panels.
Where the record names an env, the arm is posed at each logged joint reading in that env
(reset with the record's seed, so the camera and the goal are the episode's), and the
Jacobian panel is the record's controller fed the logged measurements (as ``pkm-gym
replay`` does) against the env's exact Jacobian at the logged joint angles; a camera's
record (``pkm-gym servo --camera``) shows its features on a plain canvas."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from pkm_gym.benchmarks.harness.episode import make_measuring_controller
from pkm_gym.benchmarks.harness.step_log import logged_measurements
from pkm_gym.benchmarks.harness.suites import check_env_id
from pkm_gym.benchmarks.records import read_records, record_key
from pkm_gym.viewer.image import TaskImage, canvas
from pkm_gym.viewer.state import ViewState, cosine


def record_label(record: dict[str, Any]) -> str:
    """``"suite / controller / seed 3"``: how the viewer names a record."""
    suite, controller, seed = record_key(record)
    return f"{suite} / {controller} / seed {seed}"


def replayable(path: Path) -> list[dict[str, Any]]:
    """The records of an ``episodes.jsonl`` that hold a step log; ValueError when none
    does (or the file holds none, or is not one)."""
    if not path.is_file():
        raise ValueError(f"no episodes file at {path}")
    records = [record for record in read_records(path) if record.get("steps")]
    if not records:
        raise ValueError(f"{path} holds no record with a step log to replay")
    return records


class LoggedEpisode:
    """The episode of ``record`` (a bench record with a step log) at step 0; ``step``
    moves on one logged step, ``reset`` back to the start, ``state`` is what the viewer
    shows (with an image when ``image``). ValueError for a record without a usable step
    log or whose env cannot be made."""

    def __init__(self, record: dict[str, Any], image: bool = True) -> None:
        if not record.get("steps"):
            raise ValueError(f"{record_label(record)}: the record has no step log")
        self.record, self.image = record, image
        self.spec, self.measurements, self.actions = logged_measurements(record["steps"])
        self.index = 0
        self.errors = tuple(m.rms_px for m in self.measurements)
        self.env: gym.Env | None = None
        self._images: TaskImage | None = None
        self._tangents: list[tuple[np.ndarray, np.ndarray] | None] = [None] * (self.steps + 1)
        if record["env"] is not None:
            self._pose_env(record)
            self._tangents = self._replayed_tangents()

    def _pose_env(self, record: dict[str, Any]) -> None:
        """The record's env reset to its task; scratch data for the logged poses."""
        check_env_id(record["env"])
        try:
            self.env = gym.make(record["env"], **record["env_kwargs"])
            self.env.reset(seed=record["seed"], options=record.get("reset_options"))
        except TypeError as error:  # unknown options
            raise ValueError(f"{record_label(record)}: {error}") from None
        base = self.env.unwrapped
        self._data = mujoco.MjData(base.model)
        self._full_q = np.array(base.data.qpos)
        self._active = np.array(base.active)

    @property
    def steps(self) -> int:
        """The episode's logged steps (actions)."""
        return len(self.actions)

    @property
    def done(self) -> bool:
        return self.index == self.steps

    def step(self) -> bool:
        """The next logged step; False, with nothing done, at the end."""
        if self.done:
            return False
        self.index += 1
        return True

    def reset(self) -> None:
        """Back to the episode's first measurement."""
        self.index = 0

    def _replayed_tangents(self) -> list[tuple[np.ndarray, np.ndarray] | None]:
        """For each step t (0..T), the directional derivatives J u (px/rad) of the step
        into it, as ``Episode`` takes them: the record's controller's estimate after it
        acted on the logged measurement t - 1 and the exact Jacobian there, along the
        logged action's direction u; None at the start, for a step that did not move or
        where the controller holds no estimate or cannot act on logged measurements."""
        tangents: list[tuple[np.ndarray, np.ndarray] | None] = [None]
        record, base = self.record, self.env.unwrapped
        try:
            controller = make_measuring_controller(
                record["controller"],
                self.spec,
                lambda: gym.make(record["env"], **record["env_kwargs"]),
            )
        except ValueError:  # it reads privileged info
            return tangents * (self.steps + 1)
        controller.reset(self.measurements[0])
        for m, action in zip(self.measurements[:-1], self.actions, strict=True):
            controller.act(m)
            estimate = controller.jacobian_estimate
            if estimate is None or not np.any(action):
                tangents.append(None)
                continue
            self._full_q[self._active] = m.q
            direction = action / np.linalg.norm(action)
            exact = base.feature_jacobian(self._full_q)
            tangents.append((estimate @ direction, exact @ direction))
        return tangents

    def state(self) -> ViewState:
        """What the viewer shows at the present step (``ViewState``)."""
        m, record = self.measurements[self.index], self.record
        features, goal = m.features_px.reshape(-1, 2), m.goal_px.reshape(-1, 2)
        estimated, exact = self._tangents[self.index] or (None, None)
        image = None
        if self.image and self.env is None:
            image = canvas(self.spec.image_size, features, goal)
        elif self.image:
            image = self._image_panel().frame(self.data, self.goal_data, features, goal)
        return ViewState(
            iteration=self.index,
            rms_px=m.rms_px,
            phase=record["phases"][self.index - 1] if self.index else "start",
            errors_px=self.errors[: self.index + 1],
            phases=tuple(record["phases"][: self.index]),
            features_px=features,
            goal_px=goal,
            hidden=~m.visible,
            q=np.array(m.q),
            estimated=estimated,
            exact=exact,
            cosine=None if estimated is None else cosine(estimated, exact),
            done=self.done,
            success=self.done and record["success"],
            failure=record["failure"] if self.done else None,
            image=image,
        )

    def _image_panel(self) -> TaskImage:
        if self._images is None:
            base = self.env.unwrapped
            self._images = TaskImage(
                base.model, base.image_size, base.camera_name, tuple(base.hidden_groups)
            )
        return self._images

    # ----- the scene, for the 3D view (None for a camera's record) ---------------------
    @property
    def model(self) -> mujoco.MjModel | None:
        return None if self.env is None else self.env.unwrapped.model

    @property
    def data(self) -> mujoco.MjData | None:
        """The arm at the present step's logged joint angles."""
        if self.env is None:
            return None
        self._full_q[self._active] = self.measurements[self.index].q
        self._data.qpos[:] = self._full_q
        model = self.env.unwrapped.model
        mujoco.mj_kinematics(model, self._data)
        mujoco.mj_camlight(model, self._data)
        return self._data

    @property
    def goal_data(self) -> mujoco.MjData | None:
        """The arm at the goal of the record's task (the seed's, or the one set by hand)."""
        return None if self.env is None else self.env.unwrapped._goal_data

    @property
    def camera_id(self) -> int | None:
        return None if self.env is None else self.env.unwrapped.sensor.cam_id

    def close(self) -> None:
        if self._images is not None:
            self._images.close()
            self._images = None
        if self.env is not None:
            self.env.close()
            self.env = None
