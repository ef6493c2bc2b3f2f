"""The pkm-gym task: drive an arm so that the camera's image features reach a goal image.

Eye-to-hand: a fixed camera sees markers on the hand. Eye-in-hand: the wrist camera sees
landmarks fixed in the scene. The action is the report's joint displacement delta q
(rad), scaled to [-1, 1] by ``max_step``; features are the image coordinates (px) of the
tracked points, ordered (x0, y0, x1, y1, ...). The env wires the parts together: options
(``options``), the perceptual map (``pkm_gym.sensor``), the task family and its sampling
(``pkm_gym.tasks``), the reward (``reward``) and the frames (``scene_render``); its
measurement, its observation and info, and its rendering are parts of their own
(``env_features``, ``env_observation``, ``env_rendering``).

A ``copy.deepcopy`` or pickle of an env holds its whole state (MuJoCo data, model,
generators, task), so the copy continues the episode bit for bit; only the offscreen
renderer is not copied (the copy opens its own when it first renders).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Annotated, Any, Literal

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.envs.registration import EnvSpec
from pydantic import Field

from pkm_gym.assets import load_model, mjcf_dir
from pkm_gym.envs.camera.task_camera import TaskCamera
from pkm_gym.envs.env_features import EnvFeatures
from pkm_gym.envs.env_observation import EnvObservation
from pkm_gym.envs.env_rendering import EnvRendering
from pkm_gym.envs.occlusion import LostCounter
from pkm_gym.envs.options import (
    RENDER_MODES,
    EnvOptions,
    NonNegative,
    Positive,
    RenderMode,
    RenderModes,
    StartWithin,
    given_options,
    one_of,
    reset_options,
)
from pkm_gym.envs.pose_error import PoseFrame
from pkm_gym.envs.reward import FeatureReward
from pkm_gym.envs.scene_render import SceneRenderer
from pkm_gym.envs.spaces import env_spaces, joint_normaliser
from pkm_gym.measurement import ServoSpec, commanded_angles_one
from pkm_gym.mjcf_builder import compile_model, model_file_name
from pkm_gym.registry import EYE_TO_HAND, MAX_EPISODE_STEPS, get_view
from pkm_gym.robots import get_robot, get_style
from pkm_gym.sensor import tracked_points
from pkm_gym.tasks import draw_task, task_spec

STEP_SECONDS = 0.05  # simulated time of one env step, s (render_fps = 20)
POSITION_SUBSTEPS = 25  # MuJoCo steps of 2 ms per env step in "position" control


class PKMEnv(EnvFeatures, EnvObservation, EnvRendering, gym.Env):
    """Goal-conditioned visual servoing of a PUMA 560 or Kawasaki Js-10 (see module doc;
    every option: the signature, ``pkm_gym.envs.options.EnvOptions`` and the README).

    Observation (Dict, float32): ``observation`` = features normalised to [-1, 1] by
    the image size, joint positions normalised by their limits, visibility mask;
    ``achieved_goal`` = normalised features; ``desired_goal`` = normalised goal
    features. Reward: minus the normalised RMS feature error (``reward="dense"``) or
    -1 until success (``"sparse"``). ``info`` carries pixel features and goal,
    ``hidden`` (points not detected this frame, holding their last value), ``rms_px``,
    ``is_success``, ``failure`` and, named as privileged (analysis and the baselines
    that need them only), the exact feature Jacobian (px/rad), q, pose error (m, rad;
    the hand's, eye-in-hand the wrist camera's) and, at reset, the camera's nominal
    calibration (``envs.task_camera``). ``servo_spec`` is the arm and camera as a
    controller sees them (``pkm_gym.measurement``).
    """

    metadata = {
        "render_modes": RenderModes(RENDER_MODES),
        "render_fps": int(round(1 / STEP_SECONDS)),
    }

    def __init__(
        self,
        *,
        robot: str = "puma560",
        camera: Literal["eye_to_hand", "eye_in_hand"] = "eye_to_hand",
        n_joints: Annotated[int, one_of(2, 3, 6, 7)] = 6,
        features: Literal["model", "image"] = "model",
        n_markers: Annotated[int, one_of(1, 3, 4)] | None = None,
        landmarks: Literal["board", "far"] = "board",
        control: Literal["kinematic", "position"] = "kinematic",
        image_size: Annotated[tuple[int, int], Field(strict=False)] = (640, 480),
        max_step: Annotated[float, Field(gt=0, le=3.15)] = 0.05,
        success_px: Positive = 1.0,
        pixel_noise: Annotated[float, Field(ge=0, le=20)] = 0.0,
        camera_jitter_m: Annotated[float, Field(ge=0, le=0.1)] = 0.0,
        camera_jitter_rad: Annotated[float, Field(ge=0, le=0.35)] = 0.0,
        random_camera: bool = False,
        pose_observable: bool = False,
        camera_error_m: Annotated[float, Field(ge=0, le=0.5)] = 0.0,
        camera_error_deg: Annotated[float, Field(ge=0, le=45)] = 0.0,
        focal_error_pct: Annotated[float, Field(ge=0, le=50)] = 0.0,
        on_lost: Literal["end", "continue"] = "continue",
        lost_steps: Annotated[int, Field(ge=1, le=1000)] = 30,
        reward: Literal["dense", "sparse", "log"] = "dense",
        failure_reward: Annotated[float, Field(le=0, allow_inf_nan=False)] | None = None,
        error_obs: bool = False,
        terminate_on_success: bool = True,
        margin_px: NonNegative = 30.0,
        start_within_rad: StartWithin = 1.0,
        image_obs: bool = False,
        render_mode: RenderMode | None = None,
        render_camera: Literal["task", "scene"] = "task",
        render_overlay: bool = True,
        privileged_info: bool = False,
        **deprecated: Any,
    ) -> None:
        """Every option of ``EnvOptions``, keyword only, in its order (units, ranges and
        meaning: ``pkm_gym.envs.options`` and docs/environments.md), validated there.
        The signature is written out by hand, so that ``help(PKMEnv)`` and an IDE show
        each option with its type and default; tests/test_env_signature.py holds it
        equal to ``EnvOptions``. ``**deprecated``: the renamed ``goal_radius`` and
        ``camera_jitter``, taken with a DeprecationWarning; any other name is refused
        with the TypeError that lists the options."""
        self._spec: EnvSpec | None = None  # set by gym.make
        given = given_options(locals(), PKMEnv.__init__.__kwdefaults__, deprecated)
        self.options = opts = EnvOptions.from_kwargs(**given)
        self._set_up_task(opts)
        self._set_up_model(opts)
        self._set_up_step(opts)
        self._set_up_episode()

    def _set_up_task(self, opts: EnvOptions) -> None:
        """The arm, the view and the task family of the options."""
        self.robot = get_robot(opts.robot)
        self.view = get_view(opts.camera)
        self.camera_name = self.view.mjcf_camera
        self.n_joints, self.n_points = opts.n_joints, opts.points
        self.n_features = 2 * self.n_points
        self.image_size = opts.image_size
        self.max_step, self.success_px = opts.max_step, opts.success_px
        self.render_mode, self.render_camera = opts.render_mode, opts.render_camera
        self.render_overlay = opts.render_overlay
        self.task = task_spec(
            self.robot,
            self.view,
            opts.n_joints,
            self.n_points,
            opts.landmarks,
            opts.margin_px,
            opts.features,
            opts.pose_observable,
        )

    def _set_up_model(self, opts: EnvOptions) -> None:
        """The MuJoCo model and data, the sensor and the camera's calibration."""
        width, height = opts.image_size
        self.model = _load_model(self.robot.name, opts.pose_observable)
        if width > self.model.vis.global_.offwidth or height > self.model.vis.global_.offheight:
            raise ValueError(f"image_size={opts.image_size!r} exceeds the offscreen buffer")
        self.data, self._goal_data = mujoco.MjData(self.model), mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        self._points = points = tracked_points(self.view, self.n_points, opts.landmarks)
        self.sensor = self._make_sensor()
        self.hidden_groups = points.hidden_groups
        self.point_names = list(points.sites)
        self.cameras = TaskCamera(self.model, self.sensor.cam_id, self.view == EYE_TO_HAND, opts)
        #: Whose pose error ``privileged_pose_error`` is: the hand's or the wrist camera's.
        self._pose_frame = PoseFrame(
            self.model, None if self.view == EYE_TO_HAND else self.sensor.cam_id
        )
        self._lost = LostCounter(self.n_points, opts.lost_steps)
        self.active = np.array(self.task.active)
        self.held_q = np.array(self.task.held_q)
        self.q_low, self.q_high = np.array(self.task.q_low), np.array(self.task.q_high)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)  # camera poses valid before any reset

    def _set_up_step(self, opts: EnvOptions) -> None:
        """The reward, the spaces and the step's constants."""
        self.reward_fn = FeatureReward(opts.reward, self.image_size, self.n_points, opts.success_px)
        #: Added to the reward of a step that ends the episode in a failure (reward.py).
        self.failure_reward = self.reward_fn.failure_reward(opts.failure_reward, MAX_EPISODE_STEPS)
        self._q_gain, self._q_offset = joint_normaliser(
            self.q_low[self.active], self.q_high[self.active]
        )
        # Per-step constants as Python floats (the step's arithmetic is on floats).
        self._active_low = self.q_low[: self.n_joints].tolist()
        self._active_high = self.q_high[: self.n_joints].tolist()
        self._q_norm = list(zip(self._q_gain.tolist(), self._q_offset.tolist(), strict=True))
        self._inverse_scale = self.reward_fn.inverse_scale.tolist()
        self._kinematic = opts.control == "kinematic"
        self._model_step = opts.features == "model"
        self._count_lost = opts.on_lost == "continue"
        self._end_on_success = opts.terminate_on_success
        width, height = opts.image_size
        self._corner = (float(width), float(height))
        self.action_space, self.observation_space = env_spaces(self.n_joints, self.n_points, opts)
        self.servo_spec = ServoSpec(
            self.n_joints,
            self.q_low[self.active],
            self.q_high[self.active],
            self.max_step,
            self.n_points,
            self.image_size,
        )

    def _set_up_episode(self) -> None:
        """The renderer and the state of an episode before its first reset."""
        self.frames = SceneRenderer(
            self.model, self.image_size, self.camera_name, self.hidden_groups
        )
        self.goal_px = np.zeros(self.n_features)
        self.features_px = np.zeros(self.n_features)
        self.q_goal = np.zeros(self.robot.n_joints)
        self._all_visible = np.ones(self.n_points, dtype=bool)
        self._ones = [1.0] * self.n_points
        #: The observation's visibility entries (1.0 seen, 0.0 hidden), ``_ones`` when
        #: every point is seen, and the normalised features (2k Python floats).
        self._visible: list[float] = self._ones
        self._achieved: list[float] = [0.0] * self.n_features
        self._tracking = False
        self._needs_reset = True
        self._camera_moves = True  # the wrist camera's pose follows each move (reset sets it)
        self._desired32 = np.zeros(self.n_features, dtype=np.float32)
        #: Wall time (s) spent on the privileged info since the env was made.
        self.privileged_seconds = 0.0

    @property
    def spec(self) -> EnvSpec | None:
        """The spec ``gym.make`` gave the env, its kwargs in JSON's form (tuples as
        lists, which the options take alike), so that ``EnvSpec.from_json(spec.to_json())
        == spec``: the JSON round trip turns a tuple (``image_size=(320, 240)``) into a
        list, and specs compare their kwargs with ``==``."""
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        self._spec = None if value is None else replace(value, kwargs=_as_json(value.kwargs))

    def __getstate__(self) -> dict[str, Any]:
        """The whole state but the offscreen renderer (GL: not copied), for copy and
        pickle: the copy continues the episode bit for bit."""
        state = self.__dict__.copy()
        state["frames"] = SceneRenderer(
            self.model, self.image_size, self.camera_name, self.hidden_groups
        )
        return state

    # ----- action scale helpers (controllers use these, never a guessed scale) --------
    def action_to_radians(self, action: np.ndarray) -> np.ndarray:
        """Joint displacement (rad) commanded by ``action`` in [-1, 1]."""
        return np.clip(np.asarray(action, dtype=float), -1.0, 1.0) * self.max_step

    def radians_to_action(self, dq: np.ndarray) -> np.ndarray:
        """The action in [-1, 1] (float32) that commands ``dq`` rad, clipped."""
        return np.clip(np.asarray(dq, dtype=float) / self.max_step, -1.0, 1.0).astype(np.float32)

    # ----- Gymnasium API ------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """New task: initial and goal configurations, seeded, or from ``options``
        (``q_init``, ``q_goal``, rad; ValueError when infeasible, after which ``step``
        refuses to run until a reset succeeds)."""
        self._needs_reset = True
        super().reset(seed=seed)
        options = reset_options(options, ("q_init", "q_goal"))
        opts = self.options
        nominal_camera = self.cameras.reset(self.np_random, seed)
        if self.cameras.changes_model:
            self.sensor = self._make_sensor()
        if opts.control == "position":
            mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        self._set_q(self.data, self.held_q)
        self.sensor.fix_camera(self.data)
        self._camera_moves = self.sensor.moves_with_hand
        q_init, q_goal = draw_task(
            self.task,
            self.sensor,
            self.data,
            self._scratch,
            self.np_random,
            options,
            opts.start_within_rad,
        )
        self.q_goal = q_goal
        self._set_q(self._goal_data, q_goal)
        goal_px, _, failure = self._features(self._goal_data)
        if failure is not None:
            raise ValueError(f"goal features unusable: {failure}")
        self.goal_px = np.array(goal_px)
        self._desired32 = self.reward_fn.normalise(self.goal_px).astype(np.float32)
        self._set_q(self.data, q_init)
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = q_init
        self._tracking = False  # first frame of an episode: search all of it
        self._lost.reset()
        features, visible, failure = self._features(self.data)
        if opts.on_lost == "continue":
            self._lost.update(visible)
        self._set_features(features, visible)
        self._tracking = True
        self._needs_reset = False
        obs = self._observation(self.data.qpos[: self.n_joints].tolist())
        rms_px = self.reward_fn.rms_px_one(obs["achieved_goal"], self._desired32)
        info = self._info(failure, False, rms_px)
        if opts.privileged_info:
            goal_jacobian = self.sensor.jacobian_data(self._goal_data)
            info["privileged_goal_jacobian"] = goal_jacobian[:, self.active]
            info["privileged_nominal_camera"] = nominal_camera
        return obs, info

    def step(self, action: np.ndarray):
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (no task yet, or the last reset failed)")
        n = self.n_joints
        commanded = self.data.qpos if self._kinematic else self.data.ctrl
        limited, clipped = commanded_angles_one(
            commanded[:n].tolist(),
            self._action_values(action),
            self.max_step,
            self._active_low,
            self._active_high,
        )
        commanded[:n] = limited
        if self._kinematic:
            mujoco.mj_kinematics(self.model, self.data)
            if self._camera_moves:
                mujoco.mj_camlight(self.model, self.data)
            q = limited  # what qpos now holds
        else:
            for _ in range(POSITION_SUBSTEPS):
                mujoco.mj_step(self.model, self.data)
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_camlight(self.model, self.data)
            q = self.data.qpos[:n].tolist()
        features, visible, failure = self._features(self.data)
        if self._count_lost:
            if visible is self._all_visible:
                self._lost.update_all_seen()
            elif self._lost.update(visible) and not failure:
                failure = "features_lost"  # lost for more than lost_steps steps
        self._set_features(features, visible)
        obs = self._observation(q)
        rms_px = self.reward_fn.rms_px_one(obs["achieved_goal"], self._desired32)
        info = self._info(failure, clipped, rms_px)
        reward = self.reward_fn.from_rms_one(rms_px)
        if failure is not None:  # rounded to float32 as compute_reward's batches are
            reward = float(np.float32(reward + self.failure_reward))
        terminated = failure is not None or (self._end_on_success and info["is_success"])
        return obs, reward, terminated, False, info

    def _action_values(self, action: Any) -> list[float]:
        """``action`` as n Python floats; ValueError unless it is n finite real numbers."""
        action = np.asarray(action)
        if action.dtype.kind not in "fiu" or action.shape != (self.n_joints,):
            raise ValueError(
                f"action must be {self.n_joints} real numbers, got {action.dtype} {action.shape}"
            )
        if action.dtype.char not in "fd":  # float32 and float64 convert exactly as they are
            action = action.astype(float)
        values = action.tolist()
        # A sum is finite when every value is (one call), or when the values' sum overflows.
        if not math.isfinite(sum(values)) and not all(map(math.isfinite, values)):
            raise ValueError(f"action must be finite, got {values}")
        return values


def _load_model(robot_name: str, pose_observable: bool) -> mujoco.MjModel:
    """The robot's model (``assets.load_model``) or its pose-observable variant: the
    committed ``<robot>_pose.xml`` where there is one, else built in memory."""
    if not pose_observable:
        return load_model(robot_name)
    path = mjcf_dir() / model_file_name(robot_name, pose_observable=True)
    if path.is_file():
        return mujoco.MjModel.from_xml_path(str(path))
    return compile_model(get_robot(robot_name), get_style(robot_name), pose_observable=True)


def _as_json(value: Any) -> Any:
    """``value`` with every tuple, in dicts and lists too, as a list (JSON's form)."""
    if isinstance(value, dict):
        return {key: _as_json(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_as_json(item) for item in value]
    return value
