"""The report's summary rows: one per suite x controller of a run's episode records, with
the success and precision rates (each with its 95 % Wilson interval), iteration, path,
Jacobian-tracking and timing statistics and the final pose errors; the columns of
``summary.csv`` and the record groups (suites, controllers) the plots share."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from ..records import final_px
from .statistics import wilson_interval

#: Final-step error thresholds (px) of the precision columns and their plot.
THRESHOLDS_PX = (1.0, 2.0, 5.0, 10.0)
#: The columns that are rates (fractions of the episodes), each with a 95 % interval.
RATE_COLUMNS = (
    "success_rate",
    "reached_success_px",
    *(f"final_at_{t:g}px" for t in THRESHOLDS_PX),
)
#: The records' final pose error fields (``episode.final_pose_error``) and their units.
POSE_FIELDS = (
    ("final_position_error_mm", "position", "mm"),
    ("final_orientation_error_deg", "orientation", "deg"),
)
#: The pose columns: median and p90 of each pose field over the solved episodes.
POSE_COLUMNS = [
    f"{statistic}_solved_{name}_{unit}"
    for _, name, unit in POSE_FIELDS
    for statistic in ("median", "p90")
]
#: summary.csv's columns: the first ones as they always were, then the pose columns and
#: the rates' interval bounds (``<rate>_low``, ``<rate>_high``).
COLUMNS = [
    "suite",
    "controller",
    "episodes",
    "success_rate",
    "median_iterations",
    "p90_iterations",
    "reached_success_px",
    *(f"final_at_{t:g}px" for t in THRESHOLDS_PX),
    "median_final_px",
    "p90_final_px",
    "median_joint_path_rad",
    "median_jacobian_cosine",
    "wall_ms_per_step",
    "act_ms_per_step",
    "env_ms_per_step",
    "privileged_ms_per_step",
    "failures",
    *POSE_COLUMNS,
    *(f"{rate}_{bound}" for rate in RATE_COLUMNS for bound in ("low", "high")),
]


def groups(records: list[dict[str, Any]]) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """The records by (suite, controller), in first-seen order: a summary row each."""
    grouped: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for record in records:
        grouped.setdefault((record["suite"], record["controller"]), []).append(record)
    return grouped


def suites(records: list[dict[str, Any]]) -> list[str]:
    """The records' suite names, in first-seen order."""
    return list(dict.fromkeys(record["suite"] for record in records))


def controllers(records: list[dict[str, Any]]) -> list[str]:
    """The records' controller specs, in first-seen order."""
    return list(dict.fromkeys(record["controller"] for record in records))


def _statistic(
    reduce: Callable[[list[float]], Any], episodes: list[dict[str, Any]], key: str
) -> float | None:
    """``reduce`` over the episodes' ``key``, those without one (a crashed worker's)
    left out (and records older than the key); None if none has one."""
    values = [e[key] for e in episodes if e.get(key) is not None]
    return float(reduce(values)) if values else None


def precision(episodes: list[dict[str, Any]]) -> dict[str, float | None]:
    """Fraction of ``episodes`` whose final-step error is within each of ``THRESHOLDS_PX``
    (``final_at_<t>px``), fraction that ever came within the env's ``success_px``
    (``reached_success_px``, first contact), and the median and p90 final error (px).
    Crashed episodes (no errors) count as misses and are left out of the error figures."""
    finals = [final_px(e) for e in episodes]
    known = np.array([f for f in finals if f is not None], dtype=float)
    reached = [
        bool(e.get("errors_px"))
        and min(e["errors_px"]) <= e.get("env_kwargs", {}).get("success_px", 1.0)
        for e in episodes
    ]
    row: dict[str, float | None] = {"reached_success_px": float(np.mean(reached))}
    for threshold in THRESHOLDS_PX:
        row[f"final_at_{threshold:g}px"] = float((known <= threshold).sum() / len(episodes))
    row["median_final_px"] = float(np.median(known)) if len(known) else None
    row["p90_final_px"] = float(np.percentile(known, 90)) if len(known) else None
    return row


def pose_statistics(episodes: list[dict[str, Any]]) -> dict[str, float | None]:
    """``POSE_COLUMNS``: the median and p90 of the final position (mm) and orientation
    (deg) errors over the solved episodes that record them (None where none does, as in
    records older than the fields)."""
    solved = [e for e in episodes if e["success"]]
    row: dict[str, float | None] = {}
    for key, name, unit in POSE_FIELDS:
        row[f"median_solved_{name}_{unit}"] = _statistic(np.median, solved, key)
        row[f"p90_solved_{name}_{unit}"] = _statistic(
            lambda values: np.percentile(values, 90), solved, key
        )
    return row


def rate_intervals(row: dict[str, Any]) -> dict[str, float]:
    """The 95 % Wilson interval of each rate of ``row`` (``RATE_COLUMNS``, fractions of
    its ``episodes``): ``<rate>_low`` and ``<rate>_high``."""
    bounds = {}
    for rate in RATE_COLUMNS:
        low, high = wilson_interval(round(row[rate] * row["episodes"]), row["episodes"])
        bounds[f"{rate}_low"], bounds[f"{rate}_high"] = low, high
    return bounds


def summarise(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (suite, controller), in first-seen order. Iteration and pose
    statistics are over the successful episodes (failed ones run to the step limit or
    stop early); every rate has its 95 % interval (``rate_intervals``)."""
    rows = []
    for (suite, controller), episodes in groups(records).items():
        solved = [e["iterations"] for e in episodes if e["success"]]
        cosines = [c for e in episodes for c in (e["jacobian_cosines"] or []) if c is not None]
        failures = Counter(e["failure"] for e in episodes if e["failure"])
        row = {
            "suite": suite,
            "controller": controller,
            "episodes": len(episodes),
            "success_rate": len(solved) / len(episodes),
            "median_iterations": float(np.median(solved)) if solved else None,
            "p90_iterations": float(np.percentile(solved, 90)) if solved else None,
            **precision(episodes),
            "median_joint_path_rad": _statistic(np.median, episodes, "joint_path_rad"),
            "median_jacobian_cosine": float(np.median(cosines)) if cosines else None,
            "wall_ms_per_step": _statistic(np.mean, episodes, "wall_ms_per_step"),
            "act_ms_per_step": _statistic(np.mean, episodes, "act_ms_per_step"),
            "env_ms_per_step": _env_ms(episodes),
            "privileged_ms_per_step": _statistic(np.mean, episodes, "privileged_ms_per_step"),
            "failures": ", ".join(f"{k} {v}" for k, v in sorted(failures.items())),
            **pose_statistics(episodes),
        }
        rows.append(row | rate_intervals(row))
    return rows


def _env_ms(episodes: list[dict[str, Any]]) -> float | None:
    """Mean env step time per step less the privileged analysis in it, ms."""
    steps = [
        e["env_ms_per_step"] - (e.get("privileged_ms_per_step") or 0.0)
        for e in episodes
        if e.get("env_ms_per_step") is not None
    ]
    return float(np.mean(steps)) if steps else None
