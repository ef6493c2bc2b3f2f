"""The pkm-gym task: drive an arm so that the camera's image features reach a goal image.

Eye-to-hand: the fixed camera ``fixed_cam`` sees markers on the hand. Eye-in-hand: the
wrist camera ``wrist_cam`` sees landmarks fixed in the scene. The action is the report's
joint displacement delta q (rad), scaled to [-1, 1] by ``max_step``; features are the
image coordinates (px) of the tracked points, ordered (x0, y0, x1, y1, ...).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from pkm_gym.assets import load_model
from pkm_gym.camera import MUJOCO_TO_OPTICAL_AXES, PinholeCamera, focal_from_fovy
from pkm_gym.features import detect_markers, track_markers
from pkm_gym.kinematics import forward_kinematics, geometric_jacobian, point_jacobian
from pkm_gym.mjcf_builder import (
    GROUP_FAR_LANDMARK,
    GROUP_LANDMARKS,
    GROUP_MARKERS,
)
from pkm_gym.registry import MARKER_COLOURS
from pkm_gym.rendering import open_renderer, render_frame, scene_option, set_render_quality
from pkm_gym.robots import get_robot
from pkm_gym.tasks import sample_viewed_configuration

# Held joint values (rad) of the report's 2-DOF arm, Table 2.1: J3 = pi/2, J4..J6 = 0.
TABLE_2_1_HELD = np.array([0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0])
CAMERAS = {"eye_to_hand": "fixed_cam", "eye_in_hand": "wrist_cam"}
STEP_SECONDS = 0.05  # simulated time of one env step, s (render_fps = 20)
POSITION_SUBSTEPS = 25  # MuJoCo steps of 2 ms per env step in "position" control
# Task sampling: draws for a start near a sampled goal before that goal is replaced, and
# how many goals are tried.
INIT_TRIES = 2_000
GOAL_DRAWS = 10


def _choice(name: str, value: Any, valid: tuple) -> Any:
    if value not in valid:
        raise ValueError(f"{name}={value!r} is not valid; choose from {list(valid)}")
    return value


class PKMEnv(gym.Env, EzPickle):
    """Goal-conditioned visual servoing of a PUMA 560 or Kawasaki Js-10 (see module doc).

    Observation (Dict, float32): ``observation`` = features normalised to [-1, 1] by
    the image size, joint positions normalised by their limits, visibility mask;
    ``achieved_goal`` = normalised features; ``desired_goal`` = normalised goal
    features. Reward: minus the normalised RMS feature error (``reward="dense"``) or
    -1 until success (``"sparse"``). ``info`` carries pixel features and goal,
    ``rms_px``, ``is_success``, ``failure`` and, named as privileged (analysis and
    oracle baselines only), the exact feature Jacobian (px/rad), q and pose error.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1 / STEP_SECONDS))}

    def __init__(
        self,
        robot: str = "puma560",
        camera: str = "eye_to_hand",
        n_joints: int = 6,
        features: str = "model",
        n_markers: int | None = None,
        landmarks: str = "board",
        control: str = "kinematic",
        image_size: tuple[int, int] = (640, 480),
        max_step: float = 0.05,
        success_px: float = 1.0,
        pixel_noise: float = 0.0,
        camera_jitter: float = 0.0,
        reward: str = "dense",
        terminate_on_success: bool = True,
        margin_px: float = 30.0,
        goal_radius: float | None = None,
        image_obs: bool = False,
        render_mode: str | None = None,
        render_camera: str = "task",
        render_overlay: bool = True,
        privileged_info: bool = False,
    ) -> None:
        EzPickle.__init__(
            self,
            robot,
            camera,
            n_joints,
            features,
            n_markers,
            landmarks,
            control,
            image_size,
            max_step,
            success_px,
            pixel_noise,
            camera_jitter,
            reward,
            terminate_on_success,
            margin_px,
            goal_radius,
            image_obs,
            render_mode,
            render_camera,
            render_overlay,
            privileged_info,
        )
        self.robot = get_robot(robot)
        self.configuration = _choice("camera", camera, tuple(CAMERAS))
        self.camera_name = CAMERAS[camera]
        self.n_joints = _choice("n_joints", n_joints, (2, 3, 6))
        self.feature_source = _choice("features", features, ("model", "image"))
        self.landmarks = _choice("landmarks", landmarks, ("board", "far"))
        self.control = _choice("control", control, ("kinematic", "position"))
        self.reward_type = _choice("reward", reward, ("dense", "sparse"))
        self.render_mode = _choice("render_mode", render_mode, (None, "rgb_array"))
        self.render_camera = _choice("render_camera", render_camera, ("task", "scene"))
        if n_markers is None:
            n_markers = 1 if self.landmarks == "far" else 4
        self.n_points = _choice("n_markers", n_markers, (1, 3, 4))
        if self.landmarks == "far" and (camera != "eye_in_hand" or n_markers != 1):
            raise ValueError(
                'landmarks="far" is the single far landmark of the eye-in-hand '
                "example: needs camera='eye_in_hand' and n_markers=1"
            )
        if self.n_points == 1 and n_joints != 2:
            raise ValueError("n_markers=1 gives 2 features: use it with n_joints=2")
        if self.n_points == 1 and camera == "eye_to_hand" and features == "image":
            raise ValueError(
                "the single point (origin of frame 6) has no visible marker: "
                'use features="model", or n_markers=3 or 4'
            )
        width, height = (int(v) for v in image_size)
        if width < 32 or height < 32:
            raise ValueError(f"image_size must be at least 32x32, got {image_size}")
        for name, value in (("max_step", max_step), ("success_px", success_px)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")
        for name, value in (("pixel_noise", pixel_noise), ("camera_jitter", camera_jitter)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        self.image_size = (width, height)
        self.max_step = float(max_step)
        self.success_px = float(success_px)
        self.pixel_noise = float(pixel_noise)
        self.camera_jitter = float(camera_jitter)
        self.terminate_on_success = bool(terminate_on_success)
        self.margin_px = float(margin_px)
        self.goal_radius = goal_radius
        self.image_obs = bool(image_obs)
        self.render_overlay = bool(render_overlay)
        self.privileged_info = bool(privileged_info)

        self.model = load_model(self.robot.name)
        if width > self.model.vis.global_.offwidth or height > self.model.vis.global_.offheight:
            raise ValueError(f"image_size {image_size} exceeds the offscreen buffer")
        self.data = mujoco.MjData(self.model)
        self._goal_data = mujoco.MjData(self.model)
        self._cam_id = self.model.camera(self.camera_name).id
        self._nominal_cam = (
            self.model.cam_pos[self._cam_id].copy(),
            self.model.cam_quat[self._cam_id].copy(),
        )
        self.active = np.arange(self.n_joints)
        self.held_q = TABLE_2_1_HELD.copy() if self.n_joints == 2 else np.zeros(6)
        self.q_low, self.q_high = self.robot.q_min.copy(), self.robot.q_max.copy()
        if self.configuration == "eye_in_hand" and self.n_joints == 3:
            # Wrist bent by J5 = 90 deg so the camera looks down at the board over more
            # arm poses: of uniform arm poses, 5.2 % (PUMA) and 3.2 % (Js-10) see all
            # four landmarks, against 0.17 % and 0.07 % with J5 = 0 (3000 draws each).
            self.held_q[4] = np.pi / 2
        if self.landmarks == "far":
            # The report's example: J1 and J2 over a quarter revolution about the pose
            # that points the stretched arm (and camera) along y0 at the landmark.
            self.held_q[:2] = (np.pi / 2, 0.0)
            self.q_low[:2], self.q_high[:2] = (
                self.held_q[:2] - np.pi / 4,
                self.held_q[:2] + np.pi / 4,
            )

        self.point_names, self.hidden_groups = self._tracked_points()
        self._site_ids = [self.model.site(name).id for name in self.point_names]
        contiguous = self._site_ids == list(range(self._site_ids[0], self._site_ids[-1] + 1))
        self._site_rows = (
            slice(self._site_ids[0], self._site_ids[-1] + 1) if contiguous else self._site_ids
        )
        self._site_local = self.model.site_pos[self._site_ids].copy()
        self.n_features = 2 * self.n_points
        self._focal = focal_from_fovy(float(self.model.cam_fovy[self._cam_id]), height)
        self._cam_in_hand = _camera_in_body(self.model, self._cam_id)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)  # camera poses valid before any reset
        self._landmarks_world = self.data.site_xpos[self._site_ids].copy()
        self._scale = np.tile([width / 2.0, height / 2.0], self.n_points)
        self._inverse_scale = 1.0 / self._scale
        self._image_corner = np.array([float(width), float(height)])
        self._principal_point = self._image_corner / 2.0
        self._reward_scale = 1.0 / (np.hypot(width, height) / 2.0)
        span = self.q_high[self.active] - self.q_low[self.active]
        self._q_gain = 2.0 / np.maximum(span, 1e-12)
        self._q_offset = self.q_low[self.active] * self._q_gain + 1.0
        self._active_low = self.q_low[: self.n_joints].copy()
        self._active_high = self.q_high[: self.n_joints].copy()
        self._fixed_view: tuple[np.ndarray, np.ndarray] | None = None

        self.action_space = spaces.Box(-1.0, 1.0, (self.n_joints,), np.float32)
        obs_size = self.n_features + self.n_joints + self.n_points
        obs_spaces = {
            "observation": spaces.Box(-1.0, 1.0, (obs_size,), np.float32),
            "achieved_goal": spaces.Box(-1.0, 1.0, (self.n_features,), np.float32),
            "desired_goal": spaces.Box(-1.0, 1.0, (self.n_features,), np.float32),
        }
        if self.image_obs:
            obs_spaces["image"] = spaces.Box(0, 255, (height, width, 3), np.uint8)
        self.observation_space = spaces.Dict(obs_spaces)

        self._renderer: mujoco.Renderer | None = None
        self._camera: PinholeCamera | None = None
        self.goal_px = np.zeros(self.n_features)
        self.features_px = np.zeros(self.n_features)
        self.q_goal = np.zeros(6)
        self._visible = np.ones(self.n_points)
        self._all_visible = np.ones(self.n_points, dtype=bool)
        self._ones = np.ones(self.n_points)
        self._tracking = False
        self._achieved = np.zeros(self.n_features)
        self._desired = np.zeros(self.n_features)
        self._desired32 = np.zeros(self.n_features, dtype=np.float32)

    # ----- set-up helpers -------------------------------------------------------------
    def _tracked_points(self) -> tuple[list[str], tuple[int, ...]]:
        """Site names whose image points are the features, and the groups hidden from
        feature frames (the other configuration's points)."""
        if self.configuration == "eye_to_hand":
            names = ["ee"] if self.n_points == 1 else [f"marker{i}" for i in range(self.n_points)]
            return names, (GROUP_LANDMARKS, GROUP_FAR_LANDMARK)
        if self.landmarks == "far":
            return ["landmark_far"], (GROUP_MARKERS, GROUP_LANDMARKS)
        return [f"landmark{i}" for i in range(self.n_points)], (GROUP_MARKERS, GROUP_FAR_LANDMARK)

    # ----- action scale helpers (controllers use these, never a guessed scale) --------
    def action_to_radians(self, action: np.ndarray) -> np.ndarray:
        """Joint displacement (rad) commanded by ``action`` in [-1, 1]."""
        return np.clip(np.asarray(action, dtype=float), -1.0, 1.0) * self.max_step

    def radians_to_action(self, dq: np.ndarray) -> np.ndarray:
        """The action in [-1, 1] (float32) that commands ``dq`` rad, clipped."""
        return np.clip(np.asarray(dq, dtype=float) / self.max_step, -1.0, 1.0).astype(np.float32)

    # ----- kinematics and features -----------------------------------------------------
    def _set_q(self, data: mujoco.MjData, q: np.ndarray) -> None:
        data.qpos[:] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_camlight(self.model, data)

    def _camera_model(self, data: mujoco.MjData) -> PinholeCamera:
        if self.configuration == "eye_to_hand" and self._camera is not None:
            return self._camera
        return PinholeCamera.from_mujoco(self.model, data, self.camera_name, *self.image_size)

    def _model_features(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Projected pixels (k, 2) and depths (k,) of the tracked sites (the reference:
        ``PinholeCamera.project``)."""
        return self._camera_model(data).project(data.site_xpos[self._site_ids])

    def _project_sites(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The same numbers as ``_model_features`` with a few numpy calls. Fixed camera:
        homogeneous pixels [Z u, Z v, Z] = p @ M^T + b with M = K R and b = K t fixed at
        reset. Wrist camera: optical-frame points ((p - c) @ R_mj) * (1, -1, -1), R_mj the
        MuJoCo camera frame (x right, y up, z back) in world axes, c its centre."""
        points = data.site_xpos[self._site_rows]
        if self._fixed_view is not None:
            projection_t, offset = self._fixed_view
            homogeneous = points @ projection_t + offset
            depths = homogeneous[:, 2]
            if depths.min() > 0:
                return homogeneous[:, :2] / homogeneous[:, 2:], depths
            with np.errstate(divide="ignore", invalid="ignore"):
                return homogeneous[:, :2] / homogeneous[:, 2:], depths
        rotation_t = data.cam_xmat[self._cam_id].reshape(3, 3) * MUJOCO_TO_OPTICAL_AXES
        camera_points = (points - data.cam_xpos[self._cam_id]) @ rotation_t
        depths = camera_points[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            pixels = self._focal * camera_points[:, :2] / depths[:, None] + self._principal_point
        return pixels, depths

    def _features(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, str | None]:
        """Pixel features (2k,), visibility (k,), and a failure reason or None."""
        pixels, depths = self._project_sites(data)
        if depths.min() <= 0:
            return np.nan_to_num(pixels.ravel()), depths > 0, "behind_camera"
        if self.feature_source == "image":
            colours = MARKER_COLOURS[: self.n_points]
            frame = self._feature_frame(data)
            if data is self.data and self._tracking:
                previous = self.features_px.reshape(-1, 2)
                detection = track_markers(frame, previous, colours)
            else:
                detection = detect_markers(frame, colours)
            if not detection.visible.all():
                kept = np.where(detection.visible[:, None], detection.centroids, pixels)
                return kept.ravel(), detection.visible, "features_lost"
            pixels = detection.centroids
        if self.pixel_noise > 0:
            pixels = pixels + self.np_random.normal(0.0, self.pixel_noise, pixels.shape)
        if pixels.min() >= 0.0 and (pixels <= self._image_corner).all():
            return pixels.ravel(), self._all_visible, None  # all inside: the common case
        inside = ((pixels >= 0.0) & (pixels <= self._image_corner)).all(axis=1)
        return pixels.ravel(), inside, "left_image"

    def _feature_frame(self, data: mujoco.MjData) -> np.ndarray:
        renderer = self._get_renderer()
        set_render_quality(self.model, video=False)
        return render_frame(renderer, data, self.camera_name, self.hidden_groups)

    def _get_renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            # Multisampling is fixed when the GL buffer is made: none, so feature frames
            # keep flat marker colours (and cost a few ms); shadows switch per frame.
            set_render_quality(self.model, video=False)
            self._renderer = open_renderer(self.model, *self.image_size)
        return self._renderer

    def feature_jacobian(self, q: np.ndarray | None = None) -> np.ndarray:
        """Privileged: exact Jacobian (2k, n_joints), px/rad, of the model features with
        respect to the controlled joints at ``q`` (rad, all 6; default: the current q).
        Eye-to-hand: the report's section 3.2.3. Eye-in-hand: the landmark is fixed and
        the camera (R, c) moves with the hand, dX/dq_i = -R^T (w_i x (p - c) + dc/dq_i)."""
        q = self.data.qpos.copy() if q is None else np.asarray(q, dtype=float)
        robot = self.robot
        base_rotation = robot.base_in_world[:3, :3]
        hand = robot.base_in_world @ forward_kinematics(robot, q)[-1]
        rows = []
        if self.configuration == "eye_to_hand":
            cam = self._camera_model(self.data)
            for local in self._site_local:
                world = hand[:3, :3] @ local + hand[:3, 3]
                d_world = base_rotation @ point_jacobian(robot, q, local)
                d_cam = cam.rotation @ d_world
                rows.append(cam.point_jacobian(cam.to_camera(world[None]))[0] @ d_cam)
        else:
            pose = hand @ self._cam_in_hand
            rotation = pose[:3, :3].T
            centre = pose[:3, 3]
            cam = PinholeCamera(
                *self.image_size,
                self._focal,
                self.image_size[0] / 2.0,
                self.image_size[1] / 2.0,
                rotation,
                -rotation @ centre,
            )
            omega = base_rotation @ geometric_jacobian(robot, q)[3:]
            c_dot = base_rotation @ point_jacobian(robot, q, self._cam_in_hand[:3, 3])
            for p in self._landmarks_world:
                d_world = -(np.cross(omega.T, p - centre).T + c_dot)
                d_cam = rotation @ d_world
                rows.append(cam.point_jacobian(cam.to_camera(p[None]))[0] @ d_cam)
        return np.vstack(rows)[:, self.active]

    # ----- Gymnasium API ------------------------------------------------------------------
    def _normalise(self, pixels: np.ndarray) -> np.ndarray:
        """Pixels (2k,) to [-1, 1] by the image size."""
        return np.minimum(np.maximum(pixels * self._inverse_scale - 1.0, -1.0), 1.0)

    def _observation(self) -> dict[str, np.ndarray]:
        # joints stay within their limits, so q_norm is in [-1, 1] up to rounding that the
        # float32 cast removes
        q_norm = self.data.qpos[: self.n_joints] * self._q_gain - self._q_offset
        achieved = self._achieved
        obs = {
            "observation": np.concatenate([achieved, q_norm, self._visible], dtype=np.float32),
            "achieved_goal": achieved.astype(np.float32),
            "desired_goal": self._desired32.copy(),
        }
        if self.image_obs:
            renderer = self._get_renderer()
            set_render_quality(self.model, video=False)
            obs["image"] = render_frame(renderer, self.data, self.camera_name, self.hidden_groups)
        return obs

    def _rms_px(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """RMS over the points of the pixel distance between normalised feature sets
        (batches allowed: the last axis holds the features)."""
        diff = (np.asarray(achieved) - np.asarray(desired)) * self._scale
        if diff.ndim == 1:
            return np.sqrt(diff @ diff / self.n_points)
        return np.sqrt((diff * diff).sum(axis=-1) / self.n_points)

    def _reward_from_rms(self, rms_px: np.ndarray) -> np.ndarray:
        if self.reward_type == "sparse":
            return -(rms_px > self.success_px).astype(np.float32)
        return -(rms_px * self._reward_scale).astype(np.float32)

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """Dense: minus the RMS point error in normalised image units; sparse: -1 where the
        RMS point error exceeds ``success_px``, else 0. Works on batches."""
        return self._reward_from_rms(self._rms_px(achieved_goal, desired_goal))

    def _observed_rms(self, obs: dict[str, np.ndarray]) -> float:
        return float(self._rms_px(obs["achieved_goal"], obs["desired_goal"]))

    def _set_features(self, features: np.ndarray, visible: np.ndarray) -> None:
        self.features_px = features
        if visible is self._all_visible:  # every point inside: normalised within [-1, 1]
            self._visible = self._ones
            self._achieved = features * self._inverse_scale - 1.0
        else:
            self._visible = visible.astype(float)
            self._achieved = self._normalise(features)

    def _info(self, failure: str | None, clipped: bool, rms_px: float) -> dict[str, Any]:
        """``rms_px``: the RMS point error of the observation's normalised features, the
        number ``compute_reward`` sees."""
        info: dict[str, Any] = {
            "features_px": self.features_px.reshape(-1, 2).copy(),
            "goal_px": self.goal_px.reshape(-1, 2).copy(),
            "rms_px": rms_px,
            "is_success": failure is None and rms_px <= self.success_px,
            "failure": failure,
            "joint_limit": clipped,
        }
        if self.privileged_info:
            q = self.data.qpos.copy()
            info["privileged_jacobian"] = self.feature_jacobian(q)
            info["privileged_q"] = q[self.active]
            info["privileged_q_goal"] = self.q_goal[self.active].copy()
            info["privileged_pose_error"] = self._pose_error()
        return info

    def _pose_error(self) -> np.ndarray:
        """Hand pose error (position m, rotation angle rad) between current and goal."""
        current = self.data.xpos[-1], self.data.xmat[-1].reshape(3, 3)
        goal = self._goal_data.xpos[-1], self._goal_data.xmat[-1].reshape(3, 3)
        cos_angle = np.clip((np.trace(current[1].T @ goal[1]) - 1.0) / 2.0, -1.0, 1.0)
        return np.array([np.linalg.norm(current[0] - goal[0]), np.arccos(cos_angle)])

    def _jitter_camera(self) -> None:
        pos, quat = self._nominal_cam
        self.model.cam_pos[self._cam_id] = pos
        self.model.cam_quat[self._cam_id] = quat
        if self.camera_jitter > 0 and self.configuration == "eye_to_hand":
            rng = self.np_random
            self.model.cam_pos[self._cam_id] = pos + rng.normal(0, self.camera_jitter, 3)
            axis_angle = rng.normal(0, self.camera_jitter / 2.0, 3)
            turn = np.zeros(4)
            mujoco.mju_axisAngle2Quat(
                turn,
                axis_angle / max(np.linalg.norm(axis_angle), 1e-12),
                float(np.linalg.norm(axis_angle)),
            )
            out = np.zeros(4)
            mujoco.mju_mulQuat(out, turn, quat)
            self.model.cam_quat[self._cam_id] = out

    def _sample(
        self,
        rng: np.random.Generator,
        bounds: tuple[np.ndarray, np.ndarray],
        max_tries: int = 20_000,
    ) -> np.ndarray:
        return sample_viewed_configuration(
            self.robot,
            self.model,
            self.data,
            self.camera_name,
            self.point_names,
            rng,
            self.image_size,
            self.margin_px,
            hidden_groups=self.hidden_groups,
            min_camera_height=0.2 if self.configuration == "eye_in_hand" else -np.inf,
            bounds=bounds,
            line_of_sight=self.point_names != ["ee"],
            max_tries=max_tries,
        )

    def _task(self, options: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """Initial and goal configurations (rad, all 6): from ``options`` or sampled. A
        sampled goal around which no start is found (``goal_radius`` near the edge of
        the viewable set) is drawn again, up to ``GOAL_DRAWS`` times."""
        rng = self.np_random
        fixed_goal = "q_goal" in options
        for _ in range(1 if fixed_goal else GOAL_DRAWS):
            if fixed_goal:
                q_goal = self._check_task_q("q_goal", options["q_goal"])
            else:
                q_goal = self._sample(rng, self._bounds())
            if "q_init" in options:
                return self._check_task_q("q_init", options["q_init"]), q_goal
            try:
                return self._sample(rng, self._bounds(q_goal), INIT_TRIES), q_goal
            except RuntimeError:
                continue
        raise RuntimeError(
            f"no start within goal_radius={self.goal_radius} rad of "
            f"{'the given goal' if fixed_goal else f'{GOAL_DRAWS} sampled goals'} keeps "
            "every feature in view"
        )

    def _bounds(self, centre: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        low, high = self.held_q.copy(), self.held_q.copy()
        low[self.active], high[self.active] = self.q_low[self.active], self.q_high[self.active]
        if centre is not None and self.goal_radius is not None:
            low[self.active] = np.maximum(low[self.active], centre[self.active] - self.goal_radius)
            high[self.active] = np.minimum(
                high[self.active], centre[self.active] + self.goal_radius
            )
        return low, high

    def _check_task_q(self, name: str, q: Any) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape == (self.n_joints,):
            full = self.held_q.copy()
            full[self.active] = q
            q = full
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"{name} must be {self.n_joints} (or 6) finite joint angles in rad")
        if np.any(q < self.q_low - 1e-12) or np.any(q > self.q_high + 1e-12):
            raise ValueError(f"{name} is outside the joint limits")
        self._set_q(self.data, q)
        cam = self._camera_model(self.data)
        pixels, depths = cam.project(self.data.site_xpos[self._site_ids])
        if not np.all(cam.in_image(pixels, depths, 0.0)):
            raise ValueError(f"{name}: some features are behind the camera or outside the image")
        return q

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """New task: initial and goal configurations, seeded, or from ``options``
        (``q_init``, ``q_goal``, rad; ValueError when infeasible)."""
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - {"q_init", "q_goal"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; known: q_init, q_goal")
        self._jitter_camera()
        mujoco.mj_camlight(self.model, self.data)
        self._camera, self._fixed_view = None, None
        self._set_q(self.data, self.held_q)
        if self.configuration == "eye_to_hand":
            self._camera = PinholeCamera.from_mujoco(
                self.model, self.data, self.camera_name, *self.image_size
            )
            intrinsics = np.array(
                [
                    [self._focal, 0.0, self._principal_point[0]],
                    [0.0, self._focal, self._principal_point[1]],
                    [0.0, 0.0, 1.0],
                ]
            )
            projection = intrinsics @ self._camera.rotation
            self._fixed_view = (projection.T.copy(), intrinsics @ self._camera.translation)
        q_init, q_goal = self._task(options)
        self.q_goal = q_goal
        self._set_q(self._goal_data, q_goal)
        goal_px, _, failure = self._features(self._goal_data)
        if failure is not None:
            raise ValueError(f"goal features unusable: {failure}")
        self.goal_px = goal_px
        self._desired = self._normalise(goal_px)
        self._desired32 = self._desired.astype(np.float32)
        self._set_q(self.data, q_init)
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = q_init
        self._tracking = False  # first frame of an episode: search all of it
        features, visible, failure = self._features(self.data)
        self._set_features(features, visible)
        self._tracking = True
        obs = self._observation()
        info = self._info(failure, False, self._observed_rms(obs))
        if self.privileged_info:
            info["privileged_goal_jacobian"] = self.feature_jacobian(q_goal)
        return obs, info

    def step(self, action: np.ndarray):
        action = np.asarray(action, dtype=float)
        if action.shape != (self.n_joints,):
            raise ValueError(f"action must have shape ({self.n_joints},), got {action.shape}")
        if not np.isfinite(action).all():
            raise ValueError(f"action must be finite, got {action.tolist()}")
        n = self.n_joints
        commanded = self.data.qpos if self.control == "kinematic" else self.data.ctrl
        target = commanded[:n] + np.minimum(np.maximum(action, -1.0), 1.0) * self.max_step
        limited = np.minimum(np.maximum(target, self._active_low), self._active_high)
        clipped = bool((limited != target).any())
        commanded[:n] = limited
        if self.control == "kinematic":
            mujoco.mj_kinematics(self.model, self.data)
            if self._fixed_view is None:  # the wrist camera moved
                mujoco.mj_camlight(self.model, self.data)
        else:
            for _ in range(POSITION_SUBSTEPS):
                mujoco.mj_step(self.model, self.data)
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_camlight(self.model, self.data)
        features, visible, failure = self._features(self.data)
        self._set_features(features, visible)
        obs = self._observation()
        rms_px = self._observed_rms(obs)
        info = self._info(failure, clipped, rms_px)
        reward = float(self._reward_from_rms(np.float64(rms_px)))
        terminated = failure is not None or (self.terminate_on_success and info["is_success"])
        return obs, reward, terminated, False, info

    # ----- rendering -------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """RGB frame from the task camera (or ``render_camera="scene"``) with the gray
        goal ghost and, with ``render_overlay``, current (circles) and goal (crosses)
        features."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None")
            return None
        from pkm_gym.overlay import add_ghost, draw_features

        renderer = self._get_renderer()
        set_render_quality(self.model, video=True)
        camera = self.camera_name if self.render_camera == "task" else "scene_cam"
        option = scene_option(self.hidden_groups)
        renderer.update_scene(self.data, camera=camera, scene_option=option)
        add_ghost(self.model, self._goal_data, option, renderer.scene)
        frame = renderer.render()
        if self.render_overlay and self.render_camera == "task":
            frame = draw_features(
                frame, self.features_px.reshape(-1, 2), self.goal_px.reshape(-1, 2)
            )
        return frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _camera_in_body(model: mujoco.MjModel, cam_id: int) -> np.ndarray:
    """4x4 pose of a camera's optical frame (z forward, y down) in its body's frame."""
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.cam_quat[cam_id])
    pose = np.eye(4)
    pose[:3, :3] = rotation.reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    pose[:3, 3] = model.cam_pos[cam_id]
    return pose
