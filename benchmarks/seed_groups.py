"""Learned controllers trained with several seeds, scored as one: the models of a family
are named alike but for a ``_s<seed>`` suffix (``jacobian-net:puma560_eye_to_hand_6j_s0``,
``..._s1``, ...), and a family's rate on a suite is the mean over its seeds, shown with
the range of the seeds' rates and the Wilson interval of all its episodes pooled."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from pkm_gym.benchmarks.records import final_px
from pkm_gym.benchmarks.statistics import wilson_interval

#: A controller spec of a seeded model: family, then ``_s`` and the training seed.
SEEDED = re.compile(r"^(?P<family>.+)_s(?P<seed>\d+)$")
#: Final-step error thresholds (px) of the family lines.
FAMILY_THRESHOLDS_PX = (1.0, 5.0)


@dataclass(frozen=True)
class FamilyScore:
    """A family on a suite: its members (controller specs, one per training seed), and
    per threshold (px) the mean of the members' final-step rates, the lowest and highest
    member's rate, and the pooled Wilson 95 % interval (fractions)."""

    suite: str
    family: str
    members: tuple[str, ...]
    episodes: int
    mean: dict[float, float]
    lowest: dict[float, float]
    highest: dict[float, float]
    pooled: dict[float, tuple[float, float]]


def family_scores(records: list[dict[str, Any]]) -> list[FamilyScore]:
    """One score per (suite, family) with at least two seeded members, in first-seen
    order."""
    groups: dict[tuple[str, str], dict[str, list[float]]] = {}
    for record in records:
        match = SEEDED.match(record["controller"])
        if match:
            members = groups.setdefault((record["suite"], match["family"]), {})
            final = final_px(record)  # a crash (None) is a miss
            members.setdefault(record["controller"], []).append(
                float("inf") if final is None else final
            )
    scores = []
    for (suite, family), members in groups.items():
        if len(members) < 2:
            continue
        finals = {name: np.array(values) for name, values in members.items()}
        pooled = np.concatenate(list(finals.values()))
        rates = {t: [float(np.mean(f <= t)) for f in finals.values()] for t in FAMILY_THRESHOLDS_PX}
        scores.append(
            FamilyScore(
                suite,
                family,
                tuple(sorted(members)),
                len(pooled),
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
        "Models named alike but for `_s<seed>`: the mean of their final-step rates, the "
        "range over the seeds, and the Wilson 95 % interval of their episodes pooled.",
        "",
    ]
    for score in scores:
        parts = []
        for t in FAMILY_THRESHOLDS_PX:
            low, high = score.pooled[t]
            parts.append(
                f"final <= {t:g} px {100 * score.mean[t]:.0f}% (seeds "
                f"{100 * score.lowest[t]:.0f}-{100 * score.highest[t]:.0f}%, pooled "
                f"[{100 * low:.0f}-{100 * high:.0f}])"
            )
        lines.append(
            f"- {score.suite}, `{score.family}` ({len(score.members)} seeds, "
            f"{score.episodes} episodes): " + "; ".join(parts)
        )
    return lines
