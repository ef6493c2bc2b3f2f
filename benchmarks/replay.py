"""Replay: feed a logged episode's measurements to a controller and compare its actions
with the logged ones. A deterministic controller given the episode it ran gives the same
actions bit for bit; another controller shows what it would have done at each step."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from pkm_gym.benchmarks.episode import (
    make_measuring_controller,
    parse_controller,
    reads_privileged,
)
from pkm_gym.benchmarks.step_log import logged_measurements


@dataclass(frozen=True)
class ReplayResult:
    """One replayed episode: its key, the actions compared, how many were bit-identical,
    the first step that differed (None: none) and the largest difference (action units,
    1 = ``max_step`` rad)."""

    suite: str
    seed: int
    controller: str
    steps: int
    identical: int
    first_difference: int | None
    largest_difference: float

    @property
    def same(self) -> bool:
        return self.identical == self.steps


def replay_record(record: dict[str, Any], spec: str | None = None) -> ReplayResult:
    """Replay ``record`` (an episode record with a ``steps`` log) through the controller
    ``spec`` (default: the one that ran it); ValueError when the record has no step log
    or the controller cannot act on logged measurements."""
    if not record.get("steps"):
        raise ValueError("the record has no step log (batched, crashed, or an older record)")
    spec = spec or record["controller"]
    servo_spec, measurements, logged = logged_measurements(record["steps"])
    controller = make_measuring_controller(
        spec, servo_spec, lambda: gym.make(record["env"], **record.get("env_kwargs", {}))
    )
    controller.reset(measurements[0])
    actions = np.array([controller.act(m) for m in measurements[:-1]], dtype=np.float32)
    actions = actions.reshape(logged.shape)
    equal = np.all(actions.view(np.uint32) == logged.view(np.uint32), axis=1)
    differing = np.flatnonzero(~equal)
    return ReplayResult(
        record["suite"],
        int(record["seed"]),
        spec,
        len(logged),
        int(equal.sum()),
        int(differing[0]) if differing.size else None,
        float(np.max(np.abs(actions - logged), initial=0.0)),
    )


def replay_records(
    records: list[dict[str, Any]], spec: str | None = None
) -> Iterator[ReplayResult | str]:
    """Each record with a step log replayed (``replay_record``); a line saying why for
    each record skipped (no step log, or a controller that reads privileged info)."""
    for record in records:
        key = f"{record.get('suite')} / {record.get('controller')} / seed {record.get('seed')}"
        name = parse_controller(spec or record["controller"])[0]
        if not record.get("steps"):
            yield f"{key}: skipped, no step log"
        elif reads_privileged(name):
            yield f"{key}: skipped, {name} reads privileged info that the log does not hold"
        else:
            yield replay_record(record, spec)
