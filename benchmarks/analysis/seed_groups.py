"""Learned controllers trained with several seeds, scored as one: the models of a family
are named alike but for a ``_s<seed>`` suffix (``jacobian-net:puma560_eye_to_hand_6j_s0``,
``..._s1``, ...), and a family's rate on a suite is the interquartile mean over its
seeds (rliable's IQM: the mean for fewer than four seeds) with a stratified bootstrap
interval over seeds and tasks, shown beside the seeds' mean, their range and the Wilson
interval of all the family's episodes pooled."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..records import final_px
from .statistics import (
    interquartile_mean,
    stratified_bootstrap_interval,
    wilson_interval,
)

#: A controller spec of a seeded model: family, then ``_s`` and the training seed.
SEEDED = re.compile(r"^(?P<family>.+)_s(?P<seed>\d+)$")
#: Final-step error thresholds (px) of the family lines.
FAMILY_THRESHOLDS_PX = (1.0, 5.0)


@dataclass(frozen=True)
class FamilyScore:
    """A family on a suite: its members (controller specs, one per training seed), the
    tasks (seeds of the suite) every member ran, and per threshold (px), as fractions:
    the IQM of the members' final-step rates on those tasks with its stratified
    bootstrap 95 % interval (``statistics.stratified_bootstrap_interval``), the mean of
    the members' rates over all their episodes, the lowest and highest member's rate,
    and the pooled Wilson 95 % interval."""

    suite: str
    family: str
    members: tuple[str, ...]
    episodes: int
    tasks: int
    iqm: dict[float, float]
    iqm_interval: dict[float, tuple[float, float]]
    mean: dict[float, float]
    lowest: dict[float, float]
    highest: dict[float, float]
    pooled: dict[float, tuple[float, float]]


def family_scores(records: list[dict[str, Any]]) -> list[FamilyScore]:
    """One score per (suite, family) with at least two seeded members, in first-seen
    order."""
    groups: dict[tuple[str, str], dict[str, dict[int, float]]] = {}
    for record in records:
        match = SEEDED.match(record["controller"])
        if match:
            members = groups.setdefault((record["suite"], match["family"]), {})
            final = final_px(record)  # a crash (None) is a miss
            members.setdefault(record["controller"], {})[record["seed"]] = (
                float("inf") if final is None else final
            )
    scores = []
    for (suite, family), members in groups.items():
        if len(members) < 2:
            continue
        finals = {name: np.array(list(by_task.values())) for name, by_task in members.items()}
        shared = sorted(set.intersection(*(set(by_task) for by_task in members.values())))
        matrix = np.array([[members[name][task] for task in shared] for name in members])
        pooled = np.concatenate(list(finals.values()))
        rates = {t: [float(np.mean(f <= t)) for f in finals.values()] for t in FAMILY_THRESHOLDS_PX}
        scores.append(
            FamilyScore(
                suite,
                family,
                tuple(sorted(members)),
                len(pooled),
                len(shared),
                {t: interquartile_mean((matrix <= t).mean(axis=1)) for t in rates},
                {t: stratified_bootstrap_interval(matrix <= t) for t in rates},
                {t: float(np.mean(r)) for t, r in rates.items()},
                {t: min(r) for t, r in rates.items()},
                {t: max(r) for t, r in rates.items()},
                {t: wilson_interval(int((pooled <= t).sum()), len(pooled)) for t in rates},
            )
        )
    return scores


def family_section(records: list[dict[str, Any]]) -> list[str]:
    """summary.md's lines on families trained with several seeds (none if there are
    none): a bulleted line per family and suite."""
    scores = family_scores(records)
    if not scores:
        return []
    lines = [
        "",
        "## Across training seeds",
        "",
        "Models named alike but for `_s<seed>`: the interquartile mean (IQM) of their "
        "final-step rates on the tasks all of them ran, with a stratified bootstrap 95 % "
        "interval (training seeds and tasks drawn with replacement, 2,000 resamples; with "
        "fewer than four seeds the IQM is their mean), then the range over the seeds and "
        "the Wilson 95 % interval of their episodes pooled (which leaves out the spread "
        "between seeds).",
        "",
    ]
    for score in scores:
        parts = []
        for t in FAMILY_THRESHOLDS_PX:
            low, high = score.pooled[t]
            boot_low, boot_high = score.iqm_interval[t]
            parts.append(
                f"final <= {t:g} px IQM {100 * score.iqm[t]:.0f}% "
                f"[{100 * boot_low:.0f}-{100 * boot_high:.0f}] (seeds "
                f"{100 * score.lowest[t]:.0f}-{100 * score.highest[t]:.0f}%, pooled "
                f"[{100 * low:.0f}-{100 * high:.0f}])"
            )
        lines.append(
            f"- {score.suite}, `{score.family}` ({len(score.members)} seeds, "
            f"{score.tasks} tasks each, {score.episodes} episodes): " + "; ".join(parts)
        )
    return lines
