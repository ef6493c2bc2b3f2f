"""Tasks drawn in bulk for the native vector env's autoresets, and the bank that holds
them.

Drawing one task at a time costs a round of small batched tests per rejected candidate
(the wrist camera sees the board from about 1 % of the arm's poses), so the vector env
draws tasks for many episodes at once and keeps them in a ``TaskBank``: an autoreset
takes the bank's first tasks and a draw refills it when it runs low.

The draw (``draw_tasks``), all from one generator, in this order: goal candidates in
blocks of ``GOAL_BLOCK`` uniform draws within the task's ranges (one row of all joints
per candidate), each block tested at once (``tasks.viewable_batch``), until the blocks'
viewable candidates, the goals in draw order, number as many as the tasks still
needed; then, for those goals together, start candidates in rounds of 2, 4, 8, ... per
goal (uniform within ``start_within_rad`` of its goal, one (goal, candidate) row after
another), a goal's first viewable candidate its start. A goal without a start after
``INIT_TRIES`` candidates is dropped (as the single env draws a new goal then), and
goals are drawn again until the draw holds ``count`` tasks; it keeps them all, in their
goals' order. The tasks are those of the single env in distribution
(a viewable goal uniform in the ranges, a viewable start uniform near it), not the same
draws: the single env and ``tasks.sample_task_batch`` draw one candidate at a time.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.sensor import Sensor
from pkm_gym.tasks import GOAL_TRIES, INIT_TRIES, TaskSpec, viewable_batch
from pkm_gym.tasks.line_of_sight import SightLines

GOAL_BLOCK = 4096  # goal candidates drawn and tested together
FIRST_STARTS = 2  # start candidates per goal in the first round; doubled each round


def draw_tasks(
    spec: TaskSpec,
    sensor: Sensor,
    sight: SightLines | None,
    data: mujoco.MjData,
    rng: np.random.Generator,
    count: int,
    start_within_rad: float | None,
) -> tuple[np.ndarray, np.ndarray]:
    """At least ``count`` tasks (initial, goal configurations (M, joints), rad), drawn
    as the module doc says; RuntimeError when ``GOAL_TRIES`` candidates per task asked
    give fewer."""
    low, high = spec.bounds()
    starts, goals = [], []
    held, drawn = 0, 0
    while held < count:
        found = []
        while sum(map(len, found)) < count - held:
            if drawn >= GOAL_TRIES * count:
                raise RuntimeError(
                    f"{held} viewable tasks of the {count} asked in {drawn} goal candidates"
                )
            block = rng.uniform(low, high, (GOAL_BLOCK, len(low)))
            drawn += GOAL_BLOCK
            found.append(block[viewable_batch(spec, sensor, sight, data, block)])
        found = np.concatenate(found)
        start, served = _starts(spec, sensor, sight, data, rng, found, start_within_rad)
        starts.append(start[served])
        goals.append(found[served])
        held += int(served.sum())
    return np.concatenate(starts), np.concatenate(goals)


def _starts(
    spec: TaskSpec,
    sensor: Sensor,
    sight: SightLines | None,
    data: mujoco.MjData,
    rng: np.random.Generator,
    goals: np.ndarray,
    start_within_rad: float | None,
) -> tuple[np.ndarray, np.ndarray]:
    """A viewable start for each goal (G, joints; rad) and a mask of the goals served
    within ``INIT_TRIES`` candidates (the others' rows are NaN)."""
    low, high = spec.bounds()
    active = list(spec.active)
    start_low, start_high = np.tile(low, (len(goals), 1)), np.tile(high, (len(goals), 1))
    if start_within_rad is not None:
        start_low[:, active] = np.maximum(low[active], goals[:, active] - start_within_rad)
        start_high[:, active] = np.minimum(high[active], goals[:, active] + start_within_rad)
    starts = np.full(goals.shape, np.nan)
    pending = np.arange(len(goals))
    per_goal, tried = FIRST_STARTS, 0
    while len(pending) and tried < INIT_TRIES:
        per_goal = min(per_goal, INIT_TRIES - tried)
        shape = (len(pending), per_goal, goals.shape[1])
        candidates = rng.uniform(start_low[pending, None], start_high[pending, None], shape)
        flat = candidates.reshape(-1, goals.shape[1])
        ok = viewable_batch(spec, sensor, sight, data, flat).reshape(shape[:2])
        served = ok.any(axis=1)
        first = ok.argmax(axis=1)
        starts[pending[served]] = candidates[served, first[served]]
        pending = pending[~served]
        tried += per_goal
        per_goal *= 2
    return starts, ~np.isnan(starts[:, 0])


class TaskBank:
    """Tasks drawn ahead by ``draw_tasks``, taken first in, first out. A refill draws at
    least ``refill`` tasks (and at least as many as asked)."""

    def __init__(
        self,
        spec: TaskSpec,
        sensor: Sensor,
        sight: SightLines | None,
        data: mujoco.MjData,
        refill: int,
        start_within_rad: float | None,
    ) -> None:
        self._draw_args = (spec, sensor, sight, data)
        self.refill, self.start_within_rad = refill, start_within_rad
        joints = len(spec.held_q)
        self._starts, self._goals = np.empty((0, joints)), np.empty((0, joints))

    def __len__(self) -> int:
        return len(self._goals)

    def clear(self) -> None:
        """Forget the tasks held (a reseeded generator starts a fresh bank)."""
        self._starts, self._goals = self._starts[:0], self._goals[:0]

    def take(self, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """The first ``count`` tasks (initial, goal; (count, joints) rad), after a draw
        from ``rng`` appended to the bank when it holds fewer."""
        if len(self) < count:
            starts, goals = draw_tasks(
                *self._draw_args, rng, max(count - len(self), self.refill), self.start_within_rad
            )
            self._starts = np.concatenate([self._starts, starts])
            self._goals = np.concatenate([self._goals, goals])
        taken = self._starts[:count], self._goals[:count]
        self._starts, self._goals = self._starts[count:], self._goals[count:]
        return taken
