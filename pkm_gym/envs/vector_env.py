"""A native vector env: N arms of one pkm-gym task stepped together in numpy.

Kinematic control with model features needs only forward kinematics and a pinhole
projection per step, and both are batched (``Sensor.view_q``), so N arms cost about as
much as a few single envs. Observations, rewards, terminations and pixel features equal
those of N single ``PKMEnv`` on the same tasks to rounding (the test holds them to
1e-9). Gymnasium 1.x semantics: batched Dict observations, ``info`` as a dict of arrays
with ``_key`` masks, autoreset on the step after an episode ends by default.

Seeds: ``reset(seed=s)`` seeds one generator for the batch; arm i's tasks are the i-th
draws of ``pkm_gym.tasks.sample_task_batch`` from it (the same seed gives the same
batch), not the single env's task of any seed. For given tasks pass
``options={"q_init": (N, n), "q_goal": (N, n)}``; ``options={"reset_mask": mask}``
resets only the masked arms.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from pkm_gym.assets import load_model
from pkm_gym.envs.options import EnvOptions
from pkm_gym.envs.reward import FeatureReward
from pkm_gym.envs.spaces import env_spaces, error_observation, joint_normaliser
from pkm_gym.measurement import commanded_angles
from pkm_gym.registry import MAX_EPISODE_STEPS, get_view
from pkm_gym.robots import get_robot
from pkm_gym.sensor import Sensor, tracked_points
from pkm_gym.tasks import given_configuration, sample_task_batch, task_spec

#: Failure reasons by code: none, behind the camera, left the image.
FAILURES = np.array([None, "behind_camera", "left_image"], dtype=object)
#: Options the batch cannot honour, each with the value it needs.
UNBATCHED = {
    "features": "model",
    "control": "kinematic",
    "render_mode": None,
    "image_obs": False,
    "camera_jitter_m": 0.0,
    "camera_jitter_rad": 0.0,
    "random_camera": False,
    "camera_error_m": 0.0,
    "camera_error_deg": 0.0,
    "focal_error_pct": 0.0,
    "privileged_info": False,
}


class PKMVectorEnv(VectorEnv):
    """``num_envs`` arms of one task (the single env's options; see the module doc)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int = MAX_EPISODE_STEPS,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} is not valid: must be an integer >= 1")
        mode = AutoresetMode(autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode={mode.value!r} is not valid: NextStep or SameStep")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.options = opts = EnvOptions.from_kwargs(**kwargs)
        for name, needed in UNBATCHED.items():
            if getattr(opts, name) != needed:
                raise ValueError(
                    f"{name}={getattr(opts, name)!r} is not batched by the vector env; use "
                    'gym.make_vec(..., vectorization_mode="sync") or "async"'
                )
        self.num_envs, self.max_episode_steps = num_envs, int(max_episode_steps)
        robot, view = get_robot(opts.robot), get_view(opts.camera)
        self.n_joints, n_points = opts.n_joints, opts.points
        self.task = task_spec(robot, view, opts.n_joints, n_points, opts.landmarks, opts.margin_px)
        self.model = load_model(robot.name)
        self._data, self._scratch = mujoco.MjData(self.model), mujoco.MjData(self.model)
        self.sensor = Sensor(
            robot,
            self.model,
            view,
            tracked_points(view, n_points, opts.landmarks),
            opts.image_size,
            opts.pixel_noise,
        )
        self._data.qpos[:] = self.task.held_q
        mujoco.mj_kinematics(self.model, self._data)
        mujoco.mj_camlight(self.model, self._data)
        self.sensor.fix_camera(self._data)
        self.reward_fn = FeatureReward(opts.reward, opts.image_size, n_points, opts.success_px)
        self._active = list(self.task.active)
        q_low, q_high = np.array(self.task.q_low), np.array(self.task.q_high)
        self._q_gain, self._q_offset = joint_normaliser(q_low[self._active], q_high[self._active])
        self._low, self._high = q_low[: self.n_joints], q_high[: self.n_joints]
        self.single_action_space, self.single_observation_space = env_spaces(
            self.n_joints, n_points, opts
        )
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        size = (num_envs, len(self.task.held_q))
        self.q, self.q_goal, self.q_start = np.zeros(size), np.zeros(size), np.zeros(size)
        self.goal_px = np.zeros((num_envs, 2 * n_points))
        self._desired = np.zeros((num_envs, 2 * n_points), dtype=np.float32)  # normalised
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._rng = np.random.default_rng()
        self._started = False

    # ----- tasks ---------------------------------------------------------------------
    def _new_tasks(self, arms: np.ndarray, options: dict[str, Any]) -> None:
        """Draw (or take from ``options``) the tasks of ``arms`` and their goal images."""
        if "q_init" in options or "q_goal" in options:
            q_init = self._given("q_init", options, arms)
            q_goal = self._given("q_goal", options, arms)
        else:
            q_init, q_goal = sample_task_batch(
                self.task,
                self.sensor,
                self._data,
                self._rng,
                len(arms),
                self.options.start_within_rad,
            )
        goal_px, _, failure = self._measure(q_goal)
        if np.any(failure != None):  # noqa: E711  (elementwise on an object array)
            raise ValueError(f"goal features unusable: {sorted(set(failure) - {None})}")
        self.q[arms], self.q_start[arms], self.q_goal[arms] = q_init, q_init, q_goal
        self.goal_px[arms] = goal_px
        self._desired[arms] = self.reward_fn.normalise(goal_px).astype(np.float32)
        self.steps[arms] = 0

    def _given(self, name: str, options: dict[str, Any], arms: np.ndarray) -> np.ndarray:
        if name not in options:
            raise ValueError("give both q_init and q_goal (N, n) rad, or neither")
        rows = np.asarray(options[name])
        if rows.ndim != 2 or len(rows) != self.num_envs:
            raise ValueError(f"{name} must have one row per arm, shape ({self.num_envs}, n)")
        return np.array(
            [
                given_configuration(self.task, self.sensor, self._scratch, f"{name}[{i}]", rows[i])
                for i in arms
            ]
        )

    # ----- measurement ---------------------------------------------------------------
    def _measure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel features (M, 2k), visibility (M, k) and a failure per arm (object
        array: None or the reason), as ``PKMEnv._features`` gives them for model
        features."""
        pixels, depths = self.sensor.project_q(q)
        behind = np.any(depths <= 0, axis=1)
        pixels = np.where(behind[:, None, None], np.nan_to_num(pixels), pixels)
        noisy = self.sensor.add_noise(pixels, self._rng)
        pixels = np.where(behind[:, None, None], pixels, noisy)
        inside = np.all((pixels >= 0.0) & (pixels <= self.sensor.image_corner), axis=2)
        visible = np.where(behind[:, None], depths > 0, inside)
        codes = np.where(behind, 1, np.where(visible.all(axis=1), 0, 2))
        return pixels.reshape(len(q), -1), visible, FAILURES[codes]

    def _observe(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        features, visible, failure = self._measure(self.q)
        achieved = self.reward_fn.normalise(features).astype(np.float32)
        desired = self._desired.copy()  # set with each task; a copy per observation
        q_norm = self.q[:, : self.n_joints] * self._q_gain - self._q_offset
        obs = {
            "observation": np.concatenate(
                [achieved, q_norm, visible.astype(float)], axis=1, dtype=np.float32
            ),
            "achieved_goal": achieved,
            "desired_goal": desired,
        }
        if self.options.error_obs:
            obs["error"] = error_observation(achieved, desired, self.reward_fn.scale)
        rms_px = self.reward_fn.rms_px(achieved, desired)
        failed = failure != None  # noqa: E711  (elementwise on an object array)
        info = {
            "features_px": features.reshape(self.num_envs, -1, 2),
            "goal_px": self.goal_px.reshape(self.num_envs, -1, 2).copy(),
            "rms_px": rms_px,
            "is_success": ~failed & (rms_px <= self.options.success_px),
            "failure": failure,
        }
        return obs, info

    # ----- Gymnasium API -------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """New tasks for every arm (or the arms of ``options["reset_mask"]``)."""
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
                raise ValueError(f"seed={seed!r} is not valid: one integer seeds the batch")
            self._rng = np.random.default_rng(seed)
        options = dict(options or {})
        unknown = set(options) - {"q_init", "q_goal", "reset_mask"}
        if unknown:
            raise ValueError(
                f"unknown reset options {sorted(unknown)}; known: q_init, q_goal, reset_mask"
            )
        mask = np.asarray(options.pop("reset_mask", np.ones(self.num_envs, dtype=bool)))
        if mask.dtype != bool or mask.shape != (self.num_envs,):
            raise ValueError(f"reset_mask must be {self.num_envs} booleans")
        if not self._started and not mask.all():
            raise ValueError("the first reset must reset every arm")
        self._new_tasks(np.flatnonzero(mask), options)
        self._autoreset[mask] = False
        self._started = True
        obs, info = self._observe()
        info["joint_limit"] = np.zeros(self.num_envs, dtype=bool)
        return obs, _with_masks(info, mask)

    def step(self, actions: np.ndarray):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions)
        if actions.dtype.kind not in "fiu" or actions.shape != (self.num_envs, self.n_joints):
            raise ValueError(
                f"actions must be ({self.num_envs}, {self.n_joints}) real numbers, got "
                f"{actions.dtype} {actions.shape}"
            )
        actions = actions.astype(float)
        if not np.isfinite(actions).all():
            raise ValueError("actions must be finite")
        resetting = self._autoreset.copy()
        if resetting.any():
            self._new_tasks(np.flatnonzero(resetting), {})
        n = self.n_joints
        limited, cut = commanded_angles(
            self.q[:, :n], actions, self.options.max_step, self._low, self._high
        )
        moving = ~resetting
        self.q[moving, :n] = limited[moving]
        self.steps[moving] += 1
        obs, info = self._observe()
        info["joint_limit"] = moving & cut.any(axis=1)
        failed = info["failure"] != None  # noqa: E711  (elementwise on an object array)
        terminated = moving & (failed | (self.options.terminate_on_success & info["is_success"]))
        truncated = moving & (self.steps >= self.max_episode_steps)
        rewards = np.where(moving, self.reward_fn.from_rms(info["rms_px"]), 0.0).astype(float)
        done = terminated | truncated
        if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP and done.any():
            info["final_obs"] = {key: value.copy() for key, value in obs.items()}
            info["_final_obs"] = done
            info["final_info"] = _with_masks(dict(info), done)
            info["_final_info"] = done
            self._new_tasks(np.flatnonzero(done), {})
            fresh, _ = self._observe()
            for key in obs:
                obs[key][done] = fresh[key][done]
            done = np.zeros_like(done)
        self._autoreset = done
        return obs, rewards, terminated, truncated, _with_masks(info, np.ones(self.num_envs, bool))

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """The single env's ``compute_reward`` on any batch (HER)."""
        return self.reward_fn(achieved_goal, desired_goal)


def _with_masks(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """``info`` with a ``_key`` mask beside each entry (Gymnasium's vector convention)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        out[key] = value
        if not key.startswith("_") and f"_{key}" not in info:
            out[f"_{key}"] = mask.copy()
    return out
