"""The vector env's resets: which arms reset, the seeds of the batch generator or of
each arm's own, and the tasks of a reset, drawn or given.

Seeds: ``reset(seed=s)`` (one integer) seeds one generator for the batch; a reset of
every arm gives arm i the i-th task of ``pkm_gym.tasks.sample_task_batch`` from it (the
same seed gives the same batch), not the single env's task of any seed. Autoresets and
resets of some arms take tasks from a bank drawn in bulk from that generator
(``pkm_gym.tasks.task_bank``): the bank's k-th task starts the k-th episode, counted in steps
and within a step in arm order; a reset of every arm or a new seed empties it.
``reset(seed=[s_0, ..., s_{N-1}])`` gives arm i a generator of its own, seeded as
``PKMEnv.reset(seed=s_i)`` seeds the single env's, from which its tasks (this reset's
and its autoresets') and its pixel noise are drawn in the single env's order: arm i
runs the single env's episodes of seed s_i, as in a SyncVectorEnv reset with the same
list. A ``None`` keeps arm i's generator (one spawned from the batch generator if it
has none yet); ``seed=None`` keeps every generator; a later integer seed returns to the
batch generator. Given
tasks: ``options={"q_init": q, "q_goal": q}`` (both; rad, the controlled or all
joints), each (N, n) with a row per arm or (n,) for every arm. ``options={"reset_mask":
mask}`` (a numpy bool array (N,)) resets only the masked arms; the others keep their
observations and generators, and the masks of the returned ``info`` are ``mask``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium.utils import seeding

from pkm_gym.envs.options import EnvOptions
from pkm_gym.sensor import Sensor
from pkm_gym.tasks import TaskSpec, given_configuration, joint_rows, sample_task_batch
from pkm_gym.tasks.line_of_sight import SightLines
from pkm_gym.tasks.task_bank import TaskBank


class VectorResets:
    """The part of ``PKMVectorEnv`` that decides what a reset resets and with what."""

    # What it reads of the env (``PKMVectorEnv.__init__`` and ``reset`` set them):
    options: EnvOptions
    task: TaskSpec
    sensor: Sensor
    num_envs: int
    _sight: SightLines | None
    _data: mujoco.MjData
    _scratch: mujoco.MjData
    _bank: TaskBank
    _rng: np.random.Generator
    _arm_rngs: list[np.random.Generator] | None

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
