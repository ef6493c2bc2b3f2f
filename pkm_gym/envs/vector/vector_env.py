"""A native vector env: N arms of one pkm-gym task stepped together.

Kinematic control with model features needs only forward kinematics and a pinhole
projection per step, and both are batched (compiled loops, ``pkm_gym.compiled.step``,
or numpy, ``Sensor.view_q``), so N arms cost about as much as a few single envs.
Observations, rewards, terminations and pixel features equal those of N single
``PKMEnv`` on the same tasks to rounding (the test holds them to 1e-9).

It behaves as ``gymnasium.vector.SyncVectorEnv`` over the same id (Gymnasium 1.x):
batched Dict observations; ``info`` a dict of arrays, each with its ``_key`` mask,
holding the single env's keys (``features_px`` and ``goal_px`` (N, k, 2) px, ``hidden``
(N, k), ``rms_px`` px, ``is_success``, ``failure``, ``joint_limit``; with
``privileged_info=True`` also the privileged ones, batched: the exact Jacobian (N, 2k,
n) px/rad through the DH chain (``Sensor.jacobian_q``), q, goal q and pose error, and
with the arms that reset, masked to them, the goal's Jacobian and the nominal camera
(None for the others)); the autoreset
modes NextStep (the default), SameStep and Disabled (``autoreset_mode=`` keyword);
``call``, ``get_attr`` and ``set_attr`` on the single env's attributes that make sense
for the batch (``PER_ARM``, ``SHARED``, ``SETTABLE``); ``gymnasium.error.ResetNeeded``
for a step before the first reset. SameStep, as Sync lays it out: ``info["final_obs"]``
is an object array with the observation dict of each arm that finished (None for the
others), ``info["final_info"]`` the batched info of the step that finished them (masks:
the finished arms), and the rest of ``info`` is the new episodes' reset info for those
arms. Disabled: reset the finished arms with ``options={"reset_mask": mask}``.

Seeds, given tasks and resets of some arms: ``pkm_gym.envs.vector.resets``. The parts:
its arguments (``vector_arguments``), resets, measurement (``vector_measure``) and the
single env's attributes (``vector_attributes``).

Deliberate differences from Sync (each tested in ``tests/test_vector_parity.py``):

- one integer seed seeds the batch, where Sync seeds env i with s + i: the tasks are
  drawn in bulk (pass ``seed=[s + i for i in range(N)]`` for Sync's tasks);
- an all-False ``reset_mask`` resets nothing and returns the current observations,
  where Sync raises ValueError, so that a Disabled loop may pass ``terminated |
  truncated`` every step; the first reset must reset every arm (no arm has a task yet);
- a step of a finished arm in Disabled mode raises ``ResetNeeded`` naming the arms,
  where Sync only asserts (AssertionError; nothing at all under ``python -O``);
- ``get_attr``/``call`` know the ``PER_ARM`` and ``SHARED`` names only, and
  ``set_attr`` sets the ``SETTABLE`` options only, one value for the whole batch (the
  arms share their options), where Sync reaches any attribute of each env;
- ``max_episode_steps=-1`` (Gymnasium's "no time limit") is refused: episodes always
  have a limit (``None`` is the registered one, as ``gym.make`` takes it);
- ``gym.make_vec(..., vectorization_mode="vector_entry_point")`` itself refuses any
  ``vector_kwargs`` (``gymnasium.error.Error``, before a vector env is made): give
  ``autoreset_mode=...`` as a keyword, as every other option.

The step runs in compiled loops (``pkm_gym.compiled.step``) where numba is installed
(the ``fast`` extra), else in numpy; ``compiled=False`` takes the numpy path, the
reference (``compiled=True`` without numba is a ValueError). The two give the same
observations, rewards and info to rounding (about 1e-13 px), from the same draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any, Literal

import mujoco
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from pydantic import Field

from pkm_gym.assets import load_model
from pkm_gym.compiled import step as compiled_step
from pkm_gym.envs.camera.camera_pose import CameraPose
from pkm_gym.envs.options import (
    EnvOptions,
    NonNegative,
    Positive,
    RenderMode,
    StartWithin,
    given_options,
    one_of,
    reset_options,
)
from pkm_gym.envs.pose_error import chain_pose, pose_error_between
from pkm_gym.envs.reward import FeatureReward, charge_failures
from pkm_gym.envs.spaces import env_spaces, error_observation, joint_normaliser
from pkm_gym.envs.vector.arguments import (
    as_autoreset_mode,
    check_batched,
    check_compiled,
    positive_int,
)
from pkm_gym.envs.vector.attributes import PER_ARM, SETTABLE, SHARED, SyncAttributes
from pkm_gym.envs.vector.measure import FAILURES, VectorMeasurement
from pkm_gym.envs.vector.resets import VectorResets
from pkm_gym.measurement import commanded_angles
from pkm_gym.registry import MAX_EPISODE_STEPS, get_view
from pkm_gym.robots import get_robot
from pkm_gym.sensor import Sensor, tracked_points
from pkm_gym.tasks import task_spec
from pkm_gym.tasks.line_of_sight import SightLines
from pkm_gym.tasks.task_bank import TaskBank

#: The vector env and the names that code imports from here (``sb3_vector``, the tests).
__all__ = ["FAILURES", "PER_ARM", "SETTABLE", "SHARED", "PKMVectorEnv"]


class PKMVectorEnv(VectorResets, VectorMeasurement, SyncAttributes, VectorEnv):
    """``num_envs`` arms of one task (the single env's options; see the module doc)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = MAX_EPISODE_STEPS,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        compiled: bool | None = None,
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
        """The vector env's own arguments, then every option of ``EnvOptions``, keyword
        only, written out as ``PKMEnv`` writes them (tests/test_env_signature.py holds
        them equal); ``**deprecated`` as there."""
        num_envs = positive_int("num_envs", num_envs, "")
        check_compiled(compiled)
        mode = as_autoreset_mode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        given = given_options(locals(), PKMVectorEnv.__init__.__kwdefaults__, deprecated)
        self.options = opts = EnvOptions.from_kwargs(**given)
        check_batched(opts)
        self.num_envs = num_envs
        self.max_episode_steps = positive_int(
            "max_episode_steps",
            MAX_EPISODE_STEPS if max_episode_steps is None else max_episode_steps,
            f" (None: the registered {MAX_EPISODE_STEPS})",
        )
        self._set_up_model(opts, compiled)
        self._set_up_arms(opts)

    def _set_up_model(self, opts: EnvOptions, compiled: bool | None) -> None:
        """The task, the MuJoCo model, the sensor, the task bank and the step's kernels."""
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
        self._sight = (
            SightLines(robot, self.model, self.sensor.points.hidden_groups)
            if self.task.line_of_sight
            else None
        )
        self._bank = TaskBank(
            self.task, self.sensor, self._sight, self._data, self.num_envs, opts.start_within_rad
        )
        self._nominal_camera = CameraPose.from_model(self.model, self.sensor.cam_id)
        self._goal_q: np.ndarray | None = None  # the goals _goal_pose holds poses of
        self.reward_fn = FeatureReward(opts.reward, opts.image_size, n_points, opts.success_px)
        #: As the single env's: what a step that ends an arm's episode in a failure adds.
        self.failure_reward = self.reward_fn.failure_reward(opts.failure_reward, MAX_EPISODE_STEPS)
        use_kernels = compiled_step.available() if compiled is None else compiled
        self._kernels = (
            compiled_step.StepKernels.for_sensor(self.sensor, self.reward_fn)
            if use_kernels
            else None
        )

    def _set_up_arms(self, opts: EnvOptions) -> None:
        """The spaces and the arms' state before the first reset."""
        num_envs, n_points = self.num_envs, opts.points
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
        # The latest measurement of every arm: pixels (N, 2k) px, visibility, failure.
        self.features_px = np.zeros((num_envs, 2 * n_points))
        self._visible = np.ones((num_envs, n_points), dtype=bool)
        self._codes = np.zeros(num_envs, dtype=np.int8)  # failures, as FAILURES indexes
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._all_arms = np.arange(num_envs)
        self._rng = np.random.default_rng()
        self._arm_rngs: list[np.random.Generator] | None = None  # seeded one per arm
        self._started = False

    @property
    def compiled(self) -> bool:
        """True when the step runs in compiled loops (``pkm_gym.compiled.step``)."""
        return self._kernels is not None

    @property
    def n_points(self) -> int:
        """Tracked points k."""
        return self.options.points

    @property
    def max_step(self) -> float:
        """Largest joint displacement of one step, rad (action 1)."""
        return self.options.max_step

    @property
    def success_px(self) -> float:
        """RMS point error of success, px."""
        return self.options.success_px

    @property
    def image_size(self) -> tuple[int, int]:
        """Image width and height, px."""
        return self.options.image_size

    # ----- tasks ---------------------------------------------------------------------
    def _new_tasks(self, arms: np.ndarray, options: dict[str, Any], banked: bool) -> None:
        """Draw (or take from ``options``) the tasks of ``arms`` and their goal images:
        with the batch generator, from the bank when ``banked`` (autoresets and partial
        resets), else drawn afresh and the bank emptied (a reset of every arm)."""
        if "q_init" in options or "q_goal" in options:
            q_init = self._given("q_init", options, arms)
            q_goal = self._given("q_goal", options, arms)
        elif self._arm_rngs is None and banked:
            q_init, q_goal = self._bank.take(len(arms), self._rng)
        elif self._arm_rngs is None:
            self._bank.clear()
            q_init, q_goal = self._sample(self._rng, len(arms))
        else:
            drawn = [self._sample(self._arm_rngs[arm], 1) for arm in arms]
            q_init, q_goal = (np.concatenate(part) for part in zip(*drawn, strict=True))
        goal_px, _, codes = self._measure(q_goal, arms)
        if codes.any():
            raise ValueError(f"goal features unusable: {sorted(set(FAILURES[codes]) - {None})}")
        self.q[arms], self.q_start[arms], self.q_goal[arms] = q_init, q_init, q_goal
        self.goal_px[arms] = goal_px
        self._desired[arms] = self.reward_fn.normalise(goal_px).astype(np.float32)
        self.steps[arms] = 0

    def _observe(self) -> tuple[dict[str, np.ndarray], dict[str, Any], np.ndarray]:
        """Observations, info (no masks) and rewards (N,) float32 of the latest
        measurement of every arm."""
        features, visible, codes = self.features_px, self._visible, self._codes
        desired = self._desired.copy()  # set with each task; a copy per observation
        if self._kernels is None:
            achieved = self.reward_fn.normalise(features).astype(np.float32)
            q_norm = self.q[:, : self.n_joints] * self._q_gain - self._q_offset
            observation = np.concatenate(
                [achieved, q_norm, visible.astype(float)], axis=1, dtype=np.float32
            )
            rms_px = self.reward_fn.rms_px(achieved, desired)
            success = (codes == 0) & (rms_px <= self.options.success_px)
            rewards = self.reward_fn.from_rms(rms_px)
        else:
            achieved, observation, rms_px, success, rewards = self._kernels.observe(
                features, visible, codes, desired, self.q, self._q_gain, self._q_offset
            )
        obs = {"observation": observation, "achieved_goal": achieved, "desired_goal": desired}
        if self.options.error_obs:
            obs["error"] = error_observation(achieved, desired, self.reward_fn.scale)
        info = {
            "features_px": features.reshape(self.num_envs, -1, 2).copy(),
            "goal_px": self.goal_px.reshape(self.num_envs, -1, 2).copy(),
            "hidden": ~visible,
            "rms_px": rms_px,
            "is_success": success,
            "failure": FAILURES[codes],
        }
        if self.options.privileged_info:
            frames = self._chain_frames(self.q)
            info["privileged_jacobian"] = self.sensor.jacobian_frames(frames)[..., self._active]
            info["privileged_q"] = self.q[:, self._active]
            info["privileged_q_goal"] = self.q_goal[:, self._active]
            now = chain_pose(self.sensor, frames)
            info["privileged_pose_error"] = pose_error_between(*now, *self._goal_pose())
        return obs, info, rewards

    # ----- Gymnasium API -------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """New tasks for every arm (or the arms of ``options["reset_mask"]``)."""
        options = reset_options(options, ("q_init", "q_goal", "reset_mask"))
        mask = self._reset_mask(options.pop("reset_mask", None))
        if not self._started and not mask.all():
            raise ValueError("the first reset must reset every arm")
        self._seed(seed, mask)
        arms = np.flatnonzero(mask)
        if len(arms):
            self._new_tasks(arms, options, banked=not mask.all())
            self._remeasure(arms)
        self._autoreset[mask] = False
        self._started = True
        obs, info, _ = self._observe()
        info["joint_limit"] = np.zeros(self.num_envs, dtype=bool)
        self._privileged_reset(info, mask)
        return obs, _with_masks(info, mask)

    def step(self, actions: np.ndarray):
        if not self._started:
            raise ResetNeeded("call reset() before step()")
        actions = np.asarray(actions)
        if actions.dtype.kind not in "fiu" or actions.shape != (self.num_envs, self.n_joints):
            raise ValueError(
                f"actions must be ({self.num_envs}, {self.n_joints}) real numbers, got "
                f"{actions.dtype} {actions.shape}"
            )
        actions = actions.astype(float)
        if not np.isfinite(actions).all():
            raise ValueError("actions must be finite")
        mode = self.metadata["autoreset_mode"]
        resetting = self._autoreset.copy()
        if resetting.any():
            if mode == AutoresetMode.DISABLED:
                raise ResetNeeded(
                    f"arms {np.flatnonzero(resetting).tolist()} finished their episodes: "
                    'reset them with options={"reset_mask": mask} (autoreset_mode Disabled)'
                )
            self._new_tasks(np.flatnonzero(resetting), {}, banked=True)
        moving = ~resetting
        joint_limit = self._command(actions, moving)
        self.features_px, self._visible, self._codes = self._measure(self.q, self._all_arms)
        obs, info, rewards = self._observe()
        info["joint_limit"] = joint_limit
        self._privileged_reset(info, resetting)
        failed = self._codes != 0
        terminated = moving & (failed | (self.options.terminate_on_success & info["is_success"]))
        truncated = moving & (self.steps >= self.max_episode_steps)
        if failed.any():  # rounded to float32 as the single env's reward
            rewards = (rewards + np.where(failed, self.failure_reward, 0.0)).astype(np.float32)
        rewards = np.where(moving, rewards, 0.0).astype(float)
        done = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and done.any():
            obs, info = self._reset_same_step(obs, info, done)
            done = np.zeros_like(done)
        self._autoreset = done
        return obs, rewards, terminated, truncated, _with_masks(info, np.ones(self.num_envs, bool))

    def _command(self, actions: np.ndarray, moving: np.ndarray) -> np.ndarray:
        """Move the ``moving`` arms by ``actions`` (N, n) and count their steps
        (``commanded_angles``); the mask (N,) of the moving arms a joint limit cut."""
        n, max_step = self.n_joints, self.options.max_step
        if self._kernels is not None:
            return compiled_step.command(
                self.q, actions, max_step, self._low, self._high, moving, self.steps
            )
        limited, cut = commanded_angles(self.q[:, :n], actions, max_step, self._low, self._high)
        self.q[moving, :n] = limited[moving]
        self.steps[moving] += 1
        return moving & cut.any(axis=1)

    def _reset_same_step(
        self, obs: dict[str, np.ndarray], info: dict[str, Any], done: np.ndarray
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """New episodes for the ``done`` arms within the step, laid out as Sync lays
        them out: their final observations and info under ``final_obs``/``final_info``,
        their reset observations and info in place of the finished ones."""
        arms = np.flatnonzero(done)
        final_obs = np.full(self.num_envs, None, dtype=object)
        for arm in arms:
            final_obs[arm] = {key: value[arm].copy() for key, value in obs.items()}
        final_info = _with_masks(info, done)
        self._new_tasks(arms, {}, banked=True)
        self._remeasure(arms)
        obs, fresh, _ = self._observe()
        fresh["joint_limit"] = info["joint_limit"] & ~done  # a reset moves no joint
        self._privileged_reset(fresh, done)
        fresh["final_obs"], fresh["_final_obs"] = final_obs, done.copy()
        fresh["final_info"], fresh["_final_info"] = final_info, done.copy()
        return obs, fresh

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """The single env's ``compute_reward`` on any batch (HER): ``info`` is None, the
        vector env's info, or one info dict per transition."""
        reward = self.reward_fn(achieved_goal, desired_goal)
        return charge_failures(reward, info, self.failure_reward)


def _with_masks(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """``info`` with a ``_key`` mask beside each entry (Gymnasium's vector convention)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        out[key] = value
        if not key.startswith("_") and f"_{key}" not in info:
            out[f"_{key}"] = mask.copy()
    return out
