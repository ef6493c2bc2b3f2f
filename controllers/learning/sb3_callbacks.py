"""The callbacks of an SB3 or sbx run (``training``): the rows of its learning curve, one
per finished episode, and its checkpoints at rollout boundaries, where a stop signal or
the wall-clock limit stops it."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from .run_info import versions
from .state.checkpoints import StopSignals, has_checkpoint, write_checkpoint
from .state.sb3_state import run_state

#: What a checkpoint of this trainer says it is (``checkpoint.json``'s ``trainer``).
TRAINER = "sb3"


class EpisodeRecorder(BaseCallback):
    """One row per finished episode: timesteps so far, return, length, is_success."""

    def __init__(self, rows: list[tuple[int, float, int, bool]] | None = None) -> None:
        super().__init__()
        self.rows: list[tuple[int, float, int, bool]] = list(rows or [])

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:  # Monitor's summary, in the info of an episode's last step
                episode = info["episode"]
                success = bool(info.get("is_success", False))
                self.rows.append(
                    (self.num_timesteps, float(episode["r"]), int(episode["l"]), success)
                )
        return True


class Stopped(KeyboardInterrupt):
    """Training stopped at a checkpoint (a signal, or the wall-clock limit)."""


class Checkpointer(BaseCallback):
    """At each rollout boundary (the start of a rollout: the policy updated, no step of
    the rollout taken; for SAC every env step), writes a checkpoint when ``every`` env
    steps have passed since the last one (and at the first boundary of a new run), and
    after one stops training (``Stopped``) once a stop signal came or ``max_wall_s``
    passed."""

    def __init__(
        self,
        out_dir: Path,
        run: dict[str, Any],
        recorder: EpisodeRecorder,
        sessions: list[dict[str, Any]],
        every: int,
        max_wall_s: float | None,
        signals: StopSignals,
        saved_at: int | None,
    ) -> None:
        super().__init__()
        self.out_dir, self.run, self.recorder, self.sessions = out_dir, run, recorder, sessions
        self.every, self.max_wall_s, self.signals = every, max_wall_s, signals
        self.saved_at = saved_at
        self.reached_wall_clock = False
        self._start = time.perf_counter()
        self._started = time.strftime("%Y-%m-%d %H:%M:%S")

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()

    def wall_s(self) -> float:
        return time.perf_counter() - self._start

    def _on_rollout_start(self) -> None:
        if self.max_wall_s is not None and self.wall_s() >= self.max_wall_s:
            self.reached_wall_clock = True
        stop = self.reached_wall_clock or self.signals.signum is not None
        steps = self.model.num_timesteps
        if self.saved_at is None or steps - self.saved_at >= self.every or stop:
            self.save()
        if stop:
            raise Stopped

    def _on_step(self) -> bool:
        return True

    def save(self) -> None:
        """Write a checkpoint of the run as it is now (unless one of this step exists)."""
        steps = int(self.model.num_timesteps)
        if self.saved_at == steps and has_checkpoint(self.out_dir):
            return
        state, arrays = run_state(self.model)
        record = {
            "trainer": TRAINER,
            "run": self.run,
            "steps_done": steps,
            "rows": self.recorder.rows,
            "sessions": self.sessions + [self.session()],
            "state": state,
            "versions": versions(),
        }
        write_checkpoint(self.out_dir, record, arrays, steps)
        self.saved_at = steps

    def session(self) -> dict[str, Any]:
        """This session: when it began, its wall time (s) and env steps so far."""
        return {
            "started": self._started,
            "wall_s": round(self.wall_s(), 2),
            "steps_at_end": int(self.model.num_timesteps),
        }
