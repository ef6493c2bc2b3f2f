"""A native vector env: N arms of one pkm-gym task stepped together.

Kinematic control with model features needs only forward kinematics and a pinhole
projection per step, and both are batched (compiled loops, ``pkm_gym.compiled_step``,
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

Seeds: ``reset(seed=s)`` (one integer) seeds one generator for the batch; a reset of
every arm gives arm i the i-th task of ``pkm_gym.tasks.sample_task_batch`` from it (the
same seed gives the same batch), not the single env's task of any seed. Autoresets and
resets of some arms take tasks from a bank drawn in bulk from that generator
(``pkm_gym.task_bank``): the bank's k-th task starts the k-th episode, counted in steps
and within a step in arm order; a reset of every arm or a new seed empties it.
``reset(seed=[s_0, ..., s_{N-1}])`` gives arm i a generator of its own, seeded as
``PKMEnv.reset(seed=s_i)`` seeds the single env's, from which its tasks (this reset's
and its autoresets') and its pixel noise are drawn in the single env's order: arm i
runs the single env's episodes of seed s_i, as in a SyncVectorEnv reset with the same
list. A ``None`` keeps arm i's
generator (one spawned from the batch generator if it has none yet); ``seed=None``
keeps every generator; a later integer seed returns to the batch generator. Given
tasks: ``options={"q_init": q, "q_goal": q}`` (both; rad, the controlled or all
joints), each (N, n) with a row per arm or (n,) for every arm. ``options={"reset_mask":
mask}`` (a numpy bool array (N,)) resets only the masked arms; the others keep their
observations and generators, and the masks of the returned ``info`` are ``mask``.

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

The step runs in compiled loops (``pkm_gym.compiled_step``) where numba is installed
(the ``fast`` extra), else in numpy; ``compiled=False`` takes the numpy path, the
reference (``compiled=True`` without numba is a ValueError). The two give the same
observations, rewards and info to rounding (about 1e-13 px), from the same draws.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Annotated, Any, Literal

import mujoco
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from pydantic import Field

from pkm_gym import compiled_step
from pkm_gym.assets import load_model
from pkm_gym.envs.camera_pose import CameraPose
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
from pkm_gym.envs.reward import FeatureReward
from pkm_gym.envs.spaces import env_spaces, error_observation, joint_normaliser
from pkm_gym.line_of_sight import SightLines
from pkm_gym.measurement import commanded_angles
from pkm_gym.registry import MAX_EPISODE_STEPS, get_view
from pkm_gym.robots import get_robot
from pkm_gym.sensor import Sensor, tracked_points
from pkm_gym.task_bank import TaskBank
from pkm_gym.tasks import given_configuration, joint_rows, sample_task_batch, task_spec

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
    "pose_observable": False,
    "camera_error_m": 0.0,
    "camera_error_deg": 0.0,
    "focal_error_pct": 0.0,
}
#: Single-env attributes held one row per arm: ``get_attr`` gives arm i a copy of row
#: i (``q_goal`` rad, all joints; ``goal_px`` and ``features_px`` (2k,) px, the latest).
PER_ARM = ("q_goal", "goal_px", "features_px")
#: Single-env attributes the arms share: ``get_attr`` gives each arm the same object,
#: ``call`` runs a method once on the batch's arguments (``compute_reward`` is batched).
SHARED = (
    "n_joints",
    "n_points",
    "max_step",
    "success_px",
    "image_size",
    "options",
    "task",
    "compute_reward",
)
#: Options ``set_attr`` may change between steps (rad per step for ``max_step``).
SETTABLE = ("max_step",)


class PKMVectorEnv(VectorEnv):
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
        num_envs = _count("num_envs", num_envs, "")
        if compiled is not None and not isinstance(compiled, bool):
            raise ValueError(f"compiled={compiled!r} is not valid: must be None, True or False")
        if compiled and not compiled_step.available():
            raise ValueError('compiled=True needs numba: pip install "pkm-gym[fast]"')
        mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        given = given_options(locals(), PKMVectorEnv.__init__.__kwdefaults__, deprecated)
        self.options = opts = EnvOptions.from_kwargs(**given)
        for name, needed in UNBATCHED.items():
            if getattr(opts, name) != needed:
                raise ValueError(
                    f"{name}={getattr(opts, name)!r} is not batched by the vector env; use "
                    'gym.make_vec(..., vectorization_mode="sync") or "async"'
                )
        self.num_envs = num_envs
        self.max_episode_steps = _count(
            "max_episode_steps",
            MAX_EPISODE_STEPS if max_episode_steps is None else max_episode_steps,
            f" (None: the registered {MAX_EPISODE_STEPS})",
        )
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
            self.task, self.sensor, self._sight, self._data, num_envs, opts.start_within_rad
        )
        self._nominal_camera = CameraPose.from_model(self.model, self.sensor.cam_id)
        self._goal_q: np.ndarray | None = None  # the goals _goal_pose holds poses of
        self.reward_fn = FeatureReward(opts.reward, opts.image_size, n_points, opts.success_px)
        use_kernels = compiled_step.available() if compiled is None else compiled
        self._kernels = (
            compiled_step.StepKernels.for_sensor(self.sensor, self.reward_fn)
            if use_kernels
            else None
        )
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
        """True when the step runs in compiled loops (``pkm_gym.compiled_step``)."""
        return self._kernels is not None

    @property
    def _failure(self) -> np.ndarray:
        """Each arm's latest failure (object array: None or the reason of ``FAILURES``)."""
        return FAILURES[self._codes]

    @_failure.setter
    def _failure(self, failure: np.ndarray) -> None:
        names = list(FAILURES)
        self._codes = np.array([names.index(reason) for reason in failure], dtype=np.int8)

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

    def _sample(self, rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
        within = self.options.start_within_rad
        return sample_task_batch(
            self.task, self.sensor, self._sight, self._data, rng, count, within
        )

    def _given(self, name: str, options: dict[str, Any], arms: np.ndarray) -> np.ndarray:
        if name not in options:
            raise ValueError("give both q_init and q_goal (rad), or neither")
        rows = joint_rows(options[name], name)
        if rows.ndim == 1:  # one configuration for every arm, as Sync passes it to each
            rows = np.broadcast_to(rows, (self.num_envs, len(rows)))
        if rows.ndim != 2 or len(rows) != self.num_envs:
            raise ValueError(
                f"{name} must be one configuration (n,) or one row per arm ({self.num_envs}, n)"
            )
        return np.array(
            [
                given_configuration(self.task, self.sensor, self._scratch, f"{name}[{i}]", rows[i])
                for i in arms
            ]
        )

    def _seed(self, seed: int | Sequence[int | None] | None, mask: np.ndarray) -> None:
        """Seed the batch generator (one integer) or the masked arms' own generators (a
        list, one entry per arm; see the module doc). Checks everything before it
        changes anything."""
        if seed is None:
            return
        one = isinstance(seed, int | np.integer) and not isinstance(seed, bool)
        if not one and (isinstance(seed, bool) or not isinstance(seed, Sequence | np.ndarray)):
            raise ValueError(
                f"seed={seed!r} is not valid: one integer seeds the batch, a list of "
                f"{self.num_envs} (integers or None) seeds each arm"
            )
        if not one and len(seed) != self.num_envs:
            raise ValueError(
                f"If seeds are passed as a list the length must match num_envs="
                f"{self.num_envs} but got length={len(seed)}."
            )
        if one and seed < 0:  # the single env's (and Sync's) error; numpy's otherwise
            seeding.np_random(int(seed))
        if not mask.any():  # nothing resets, nothing is seeded (Sync resets no env)
            return
        if one:
            self._rng, self._arm_rngs = np.random.default_rng(seed), None
            self._bank.clear()  # same seed, same tasks: none drawn from the old generator
            return
        seeded = {  # as the single env seeds np_random (gymnasium.error.Error if bad)
            int(arm): seeding.np_random(seed[arm])[0]
            for arm in np.flatnonzero(mask)
            if seed[arm] is not None
        }
        if self._arm_rngs is None:
            self._arm_rngs = list(self._rng.spawn(self.num_envs))
        for arm, rng in seeded.items():
            self._arm_rngs[arm] = rng

    # ----- measurement ---------------------------------------------------------------
    def _measure(
        self, q: np.ndarray, arms: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel features (M, 2k) px, visibility (M, k) and a failure code per arm (int8,
        an index of ``FAILURES``) of ``arms`` at ``q`` (M, joints; rad), as
        ``PKMEnv._features`` gives them for model features."""
        if self._kernels is None:
            return self._measure_numpy(q, arms)
        pixels, depths = self._kernels.project(q)
        visible, codes = self._kernels.measure(pixels, depths, self._noise(depths, arms))
        return pixels.reshape(len(q), -1), visible, codes

    def _noise(self, depths: np.ndarray, arms: np.ndarray) -> np.ndarray | None:
        """The compiled path's pixel noise (M, k, 2) px for ``arms`` with point depths
        ``depths`` (M, k) m (None without noise), drawn as ``_measure_numpy`` draws it
        (``Sensor.add_noise``): one draw for the batch from the batch generator, or a
        row from each arm's own generator for the arms with no point behind the camera."""
        sigma = self.sensor.pixel_noise
        if sigma <= 0:
            return None
        shape = (*depths.shape, 2)
        if self._arm_rngs is None:
            return self._rng.normal(0.0, sigma, shape)
        noise = np.zeros(shape)
        for row in np.flatnonzero(~np.any(depths <= 0, axis=1)):
            noise[row] = self._arm_rngs[arms[row]].normal(0.0, sigma, shape[1:])
        return noise

    def _measure_numpy(
        self, q: np.ndarray, arms: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``_measure`` in numpy: the reference of the compiled path."""
        pixels, depths = self.sensor.project_q(q)
        behind = np.any(depths <= 0, axis=1)
        pixels = np.where(behind[:, None, None], np.nan_to_num(pixels), pixels)
        if self._arm_rngs is not None and self.sensor.pixel_noise > 0:
            for row in np.flatnonzero(~behind):  # each arm's noise from its own generator
                pixels[row] = self.sensor.add_noise(pixels[row], self._arm_rngs[arms[row]])
        else:
            noisy = self.sensor.add_noise(pixels, self._rng)
            pixels = np.where(behind[:, None, None], pixels, noisy)
        inside = np.all((pixels >= 0.0) & (pixels <= self.sensor.image_corner), axis=2)
        visible = np.where(behind[:, None], depths > 0, inside)
        codes = np.where(behind, 1, np.where(visible.all(axis=1), 0, 2)).astype(np.int8)
        return pixels.reshape(len(q), -1), visible, codes

    def _remeasure(self, arms: np.ndarray) -> None:
        """Measure ``arms`` (their new episodes' first images); the other arms keep their
        latest measurement."""
        features, visible, codes = self._measure(self.q[arms], arms)
        self.features_px[arms], self._visible[arms], self._codes[arms] = features, visible, codes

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

    def _chain_frames(self, q: np.ndarray) -> np.ndarray:
        """``Sensor.chain_frames`` of ``q`` (M, joints; rad), compiled where the step is."""
        if self._kernels is None:
            return self.sensor.chain_frames(q)
        return self._kernels.frames(q)

    def _goal_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """``chain_pose`` of every arm at its goal, kept until a goal changes."""
        if self._goal_q is None or not np.array_equal(self._goal_q, self.q_goal):
            self._goal_q = self.q_goal.copy()
            self._goal_poses = chain_pose(self.sensor, self._chain_frames(self._goal_q))
        return self._goal_poses

    def _privileged_reset(self, info: dict[str, Any], arms: np.ndarray) -> None:
        """The single env's reset-only privileged entries for the new episodes of
        ``arms`` (a mask), each with its mask, as Sync batches them (zeros and None for
        the other arms): the goal's exact Jacobian (N, 2k, n) px/rad and the nominal
        camera (the model's: the vector env takes no camera options)."""
        if not self.options.privileged_info:
            return
        jacobians = np.zeros((self.num_envs, 2 * self.n_points, self.n_joints))
        if arms.any():
            goals = self.sensor.jacobian_frames(self._chain_frames(self.q_goal[arms]))
            jacobians[arms] = goals[..., self._active]
        cameras = np.full(self.num_envs, None, dtype=object)
        cameras[arms] = self._nominal_camera
        for key, value in (("goal_jacobian", jacobians), ("nominal_camera", cameras)):
            info[f"privileged_{key}"], info[f"_privileged_{key}"] = value, arms.copy()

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

    def _reset_mask(self, mask: Any) -> np.ndarray:
        """The arms to reset (all without a mask), checked as Sync checks a mask."""
        if mask is None:
            return np.ones(self.num_envs, dtype=bool)
        if not isinstance(mask, np.ndarray):
            raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
        if mask.shape != (self.num_envs,):
            raise ValueError(
                f"`options['reset_mask']` must have shape `({self.num_envs},)`, got {mask.shape}"
            )
        if mask.dtype != np.bool_:
            raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
        return mask.copy()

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
        """The single env's ``compute_reward`` on any batch (HER)."""
        return self.reward_fn(achieved_goal, desired_goal)

    # ----- the single env's attributes, as Sync reaches them -------------------------
    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """One result per arm: attribute ``name`` of ``PER_ARM`` or ``SHARED``, a shared
        method called once with the arguments (AttributeError for other names)."""
        if name in PER_ARM:
            rows = getattr(self, name)
            return tuple(rows[arm].copy() for arm in range(self.num_envs))
        if name not in SHARED:
            raise AttributeError(
                f"the vector env gives the arms' {', '.join(PER_ARM + SHARED)}; not {name!r}"
            )
        value = getattr(self, name)
        if callable(value):
            value = value(*args, **kwargs)
        return (value,) * self.num_envs

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute ``name`` of each arm (see ``call``)."""
        return self.call(name)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """Set option ``name`` of ``SETTABLE`` for every arm: one value, or a list or
        tuple of ``num_envs`` equal values (the arms share their options), validated as
        ``gym.make`` validates it."""
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(
                "Values must be a list or tuple with length equal to the number of "
                f"environments. Got `{len(values)}` values for {self.num_envs} environments."
            )
        if name not in SETTABLE:
            raise AttributeError(f"set_attr sets {', '.join(SETTABLE)} only, not {name!r}")
        if any(value != values[0] for value in values):
            raise ValueError(f"the arms share {name}: give one value for all of them")
        current = {
            field.name: getattr(self.options, field.name)
            for field in dataclasses.fields(self.options)
        }
        self.options = EnvOptions.from_kwargs(**{**current, name: values[0]})


def _count(name: str, value: Any, note: str) -> int:
    """``value`` as an int when it is an integer >= 1 (a numpy integer too); ValueError
    naming ``name`` otherwise (a bool, a float such as 2.0, 0, a negative)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name}={value!r} is not valid: must be an integer >= 1{note}")
    return int(value)


def _autoreset_mode(value: Any) -> AutoresetMode:
    """``value`` as an AutoresetMode (a mode or its name); ValueError naming the option
    and the modes otherwise."""
    try:
        return AutoresetMode(value)
    except ValueError:
        modes = [mode.value for mode in AutoresetMode]
        raise ValueError(
            f"autoreset_mode={value!r} is not valid: must be an AutoresetMode or one of {modes}"
        ) from None


def _with_masks(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """``info`` with a ``_key`` mask beside each entry (Gymnasium's vector convention)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        out[key] = value
        if not key.startswith("_") and f"_{key}" not in info:
            out[f"_{key}"] = mask.copy()
    return out
