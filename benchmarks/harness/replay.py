"""Replay: feed a logged episode's measurements to a controller and compare its actions
with the logged ones. A deterministic controller given the episode it ran gives the same
actions bit for bit; another controller shows what it would have done at each step. The
record's outcome fields (success, final error, iterations) are checked against its log,
and an episode that cannot be replayed is reported with why."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from pkm_gym.measurement import Measurement

from .episode import (
    make_measuring_controller,
    parse_controller,
    reads_privileged,
)
from .step_log import logged_measurements
from .suites import check_env_id

#: How far (px) a record's ``final_px`` may be from the RMS error of its log's last
#: measurement: the env measures on float32 normalised features, the log holds float64
#: pixels (at most 3.2e-6 px apart over 50 episodes of the smoke suite, image features
#: with pixel noise and the eye-in-hand camera).
FINAL_PX_TOLERANCE = 1e-3


@dataclass(frozen=True)
class ReplayResult:
    """One replayed episode: its key, the actions compared, how many were bit-identical,
    the first step that differed (None: none), the largest difference (action units,
    1 = ``max_step`` rad) and what in the record's outcome fields its log contradicts
    (``outcome_differences``)."""

    suite: str
    seed: int
    controller: str
    steps: int
    identical: int
    first_difference: int | None
    largest_difference: float
    outcome: tuple[str, ...] = ()

    @property
    def same(self) -> bool:
        return self.identical == self.steps


def outcome_differences(
    record: dict[str, Any], measurements: list[Measurement], actions: np.ndarray
) -> list[str]:
    """What in ``record``'s outcome fields its step log contradicts: ``iterations`` (the
    actions logged, and the last one of a source that ended, which led to no
    measurement), ``final_px`` (the RMS error of the last measurement, within
    ``FINAL_PX_TOLERANCE``) and ``success`` (that of no failure; for an env's record, a
    success ends within the env's ``success_px`` with every point seen and a timeout
    does not; a camera's record holds no threshold)."""
    found = []
    failure, success = record["failure"], record["success"]
    iterations = len(actions) + (failure == "source_ended")
    if record["iterations"] != iterations:
        found.append(f"iterations={record['iterations']}, but the log holds {iterations}")
    final = measurements[-1]
    error = final.rms_px
    if record["final_px"] is None or not abs(record["final_px"] - error) <= FINAL_PX_TOLERANCE:
        found.append(f"final_px={record['final_px']}, but the log ends at {error:.6g} px")
    if success != (failure is None):
        found.append(f"success={success} with failure={failure!r}")
    if record["env"] is not None:
        threshold = record["env_kwargs"].get("success_px", 1.0)
        within = bool(final.visible.all()) and error <= threshold + FINAL_PX_TOLERANCE
        beyond = not final.visible.all() or error > threshold - FINAL_PX_TOLERANCE
        if success and not within:
            found.append(
                f"success=True, but the log ends at {error:.6g} px, over success_px "
                f"{threshold:g} or with a point unseen"
            )
        if failure == "timeout" and not beyond:
            found.append(f"failure='timeout', but the log ends within success_px {threshold:g}")
    return found


def replay_record(record: dict[str, Any], spec: str | None = None) -> ReplayResult:
    """Replay ``record`` (an episode record with a ``steps`` log) through the controller
    ``spec`` (default: the one that ran it), and check its outcome fields against the
    log; ValueError when the record has no step log or the controller cannot act on
    logged measurements."""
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
        tuple(outcome_differences(record, measurements, logged)),
    )


def _env_problem(record: dict[str, Any], made: dict[str, str | None]) -> str | None:
    """Why ``record``'s env id and options cannot be made (None: they can, or it is a
    camera's record); ``made`` caches the answer by id and options."""
    if record["env"] is None:
        return None
    key = json.dumps([record["env"], record["env_kwargs"]], sort_keys=True)
    if key not in made:
        try:
            check_env_id(record["env"])
            gym.make(record["env"], **record["env_kwargs"]).close()
            made[key] = None
        except (TypeError, ValueError) as error:  # unknown ids and options, bad values
            made[key] = f"env {record['env']} {record['env_kwargs']}: {error}"
    return made[key]


def replay_records(
    records: list[dict[str, Any]], spec: str | None = None
) -> Iterator[ReplayResult | str]:
    """Each record with a step log replayed (``replay_record``); for each record that
    cannot be, a line saying why: no step log, a controller that reads privileged info,
    an env id or options that cannot be made, a step log or controller that fails."""
    made: dict[str, str | None] = {}
    for record in records:
        key = f"{record['suite']} / seed {record['seed']} / {record['controller']}"
        try:
            name = parse_controller(spec or record["controller"])[0]
        except ValueError as error:
            yield f"{key}: skipped, {error}"
            continue
        if not record.get("steps"):
            yield f"{key}: skipped, no step log"
        elif reads_privileged(name):
            yield f"{key}: skipped, {name} reads privileged info that the log does not hold"
        elif (problem := _env_problem(record, made)) is not None:
            yield f"{key}: skipped, {problem}"
        else:
            try:
                yield replay_record(record, spec)
            except ValueError as error:  # a step log or controller that fails
                yield f"{key}: skipped, {error}"
