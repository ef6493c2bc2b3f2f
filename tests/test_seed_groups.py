"""Families of learned models trained with several seeds (benchmarks.seed_groups): the
IQM of the seeds' rates with its stratified bootstrap interval, the mean, the range and
the pooled Wilson interval, on hand-made records."""

from __future__ import annotations

import numpy as np
import pytest

from pkm_gym.benchmarks.analysis.report import summarise, summary_document
from pkm_gym.benchmarks.analysis.seed_groups import family_scores
from pkm_gym.benchmarks.analysis.statistics import stratified_bootstrap_interval, wilson_interval


def _record(controller: str, seed: int, final_px: float | None) -> dict:
    return {
        "suite": "S",
        "env": "pkm_gym/Puma560EyeToHand-v0",
        "env_kwargs": {"n_joints": 6},
        "controller": controller,
        "seed": seed,
        "success": final_px is not None and final_px <= 1.0,
        "iterations": 200,
        "final_px": final_px,
        "errors_px": None if final_px is None else [50.0, final_px],
        "jacobian_cosines": [],
        "failure": None if final_px is not None else "crashed",
    }


def _records() -> list[dict]:
    records = []
    # Seed 0 holds 8 of 10 tasks within 1 px, seed 1 holds 6 (and one crash), seed 2 holds 7.
    for member, good in (("_s0", 8), ("_s1", 6), ("_s2", 7)):
        for task in range(10):
            final = 0.5 if task < good else 3.0
            if member == "_s1" and task == 9:
                final = None
            records.append(_record(f"jacobian-net:arm{member}", task, final))
    records += [_record("pkm", task, 0.0) for task in range(10)]
    records += [_record("sb3:lonely_s0", task, 0.0) for task in range(10)]  # one seed alone
    return records


def test_a_family_is_its_seeds_mean_range_and_pooled_interval() -> None:
    (score,) = family_scores(_records())
    assert score.family == "jacobian-net:arm" and score.episodes == 30
    assert score.members == ("jacobian-net:arm_s0", "jacobian-net:arm_s1", "jacobian-net:arm_s2")
    assert score.mean[1.0] == pytest.approx(0.7)
    assert (score.lowest[1.0], score.highest[1.0]) == (0.6, 0.8)
    assert score.pooled[1.0] == wilson_interval(21, 30)
    # Three seeds: the IQM cuts none and is their mean on the 10 tasks all of them ran.
    assert score.tasks == 10 and score.iqm[1.0] == pytest.approx(0.7)
    solved = np.array([np.arange(10) < good for good in (8, 6, 7)])
    assert score.iqm_interval[1.0] == stratified_bootstrap_interval(solved)
    assert score.iqm_interval[1.0][0] < 0.7 < score.iqm_interval[1.0][1]
    # Within 5 px: every task but the crash.
    assert score.mean[5.0] == pytest.approx((1.0 + 0.9 + 1.0) / 3)
    assert score.pooled[5.0] == wilson_interval(29, 30)


def test_the_summary_says_it_in_its_own_section() -> None:
    records = _records()
    text = summary_document(records, summarise(records))
    section = text.split("## Across training seeds", 1)[1]
    family = "`jacobian-net:arm` (3 seeds, 10 tasks each, 30 episodes)"
    assert f"{family}: final <= 1 px IQM 70% [" in section
    assert "(seeds 60-80%, pooled [" in section
    assert "lonely" not in section
    # No table row: readers of summary.md's table see only the summary's rows.
    assert not any(line.startswith("|") for line in section.splitlines())
