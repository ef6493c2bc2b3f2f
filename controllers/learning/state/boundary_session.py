"""One session of a training run that checkpoints at boundaries of its own loop
(DAgger's iterations, the learned Jacobian's epochs): at which boundary it writes a
checkpoint, at which it stops (a stop signal, the wall-clock limit), and what it
records about itself.

A boundary is counted by what precedes it (boundary 0: nothing done yet). A checkpoint
is written at the first boundary of a new run, then at the first ``every`` boundaries
after the last one, at the boundary where the session stops, and at the end.
"""

from __future__ import annotations

import signal
import time
from typing import Any

from .checkpoints import StopSignals


class BoundarySession:
    """When a session checkpoints and stops (module doc). ``saved_at``: the boundary of
    the checkpoint it resumes from (None for a new run); ``earlier``: the records of the
    sessions before it."""

    def __init__(
        self,
        every: int,
        max_wall_s: float | None,
        signals: StopSignals,
        saved_at: int | None = None,
        earlier: list[dict[str, Any]] | None = None,
    ) -> None:
        if every < 1:
            raise ValueError(f"checkpoint_every must be >= 1, got {every}")
        if max_wall_s is not None and max_wall_s < 0:
            raise ValueError(f"max_wall_s must be >= 0 or None, got {max_wall_s}")
        self.every, self.max_wall_s, self.signals = every, max_wall_s, signals
        self.saved_at = saved_at
        self.earlier = list(earlier or [])
        self.reached_wall_clock = False
        self._start = time.perf_counter()
        self._started = time.strftime("%Y-%m-%d %H:%M:%S")

    def wall_s(self) -> float:
        """Seconds since this session began."""
        return time.perf_counter() - self._start

    def stopping(self) -> bool:
        """Whether the run stops at this boundary: a stop signal came or ``max_wall_s``
        passed (then ``reached_wall_clock``)."""
        if self.max_wall_s is not None and self.wall_s() >= self.max_wall_s:
            self.reached_wall_clock = True
        return self.reached_wall_clock or self.signals.signum is not None

    def due(self, boundary: int, stopping: bool = False) -> bool:
        """Whether a checkpoint is written at ``boundary``."""
        if self.saved_at == boundary:
            return False
        return self.saved_at is None or boundary - self.saved_at >= self.every or stopping

    def saved(self, boundary: int) -> None:
        """A checkpoint was committed at ``boundary``."""
        self.saved_at = boundary

    def sessions(self, **figures: Any) -> list[dict[str, Any]]:
        """The sessions before this one and this one: when it began, its wall time (s)
        and ``figures`` (the trainer's counts at its end)."""
        this = {"started": self._started, "wall_s": round(self.wall_s(), 2), **figures}
        return self.earlier + [this]

    @property
    def stopped_by(self) -> str | None:
        """The name of the signal that stopped the session (SIGINT, SIGTERM), if one did."""
        signum = self.signals.signum
        return None if signum is None else signal.Signals(signum).name
