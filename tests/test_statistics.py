"""The uncertainty in bench summaries: Wilson intervals and the exact McNemar test against
hand-computed cases, the seeded bootstrap, the paired comparisons of a suite's
controllers, summary.csv's old columns kept beside the new ones, and records older
than the pose error fields still summarised."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
from scipy.stats import trim_mean

from pkm_gym.benchmarks.analysis.report import (
    COLUMNS,
    summarise,
    summary_csv,
    summary_document,
    write_report,
)
from pkm_gym.benchmarks.analysis.statistics import (
    bootstrap_median_interval,
    interquartile_mean,
    mcnemar_exact,
    paired_comparisons,
    stratified_bootstrap_interval,
    wilson_interval,
)

Z2 = 1.959963984540054**2


@pytest.mark.parametrize(
    ("successes", "low", "high"),
    [
        (0, 0.0, Z2 / (10 + Z2)),  # 0.27753: the upper bound z^2 / (n + z^2)
        (10, 10 / (10 + Z2), 1.0),  # 0.72247
        (5, 0.236593, 0.763407),  # 0.5 -+ z / (1 + z^2/n) sqrt(0.25/n + z^2/(4 n^2))
    ],
)
def test_wilson_bounds_of_ten_trials(successes: int, low: float, high: float) -> None:
    assert wilson_interval(successes, 10) == pytest.approx((low, high), abs=1e-4)


def test_wilson_refuses_no_trials_and_impossible_counts() -> None:
    for successes, trials in ((0, 0), (3, 2), (-1, 4)):
        with pytest.raises(ValueError):
            wilson_interval(successes, trials)


def test_exact_mcnemar_against_hand_computed_tables() -> None:
    assert mcnemar_exact(1, 9) == 0.021484375  # 2 (C(10,0) + C(10,1)) / 2^10 = 22/1024
    assert mcnemar_exact(9, 1) == 0.021484375
    assert mcnemar_exact(0, 6) == 2 / 64
    assert mcnemar_exact(2, 3) == 1.0  # 2 (1 + 5 + 10) / 32 > 1: capped
    assert mcnemar_exact(0, 0) == 1.0  # no discordant task: no evidence
    assert mcnemar_exact(30, 70) == pytest.approx(
        2 * sum(math.comb(100, k) for k in range(31)) / 2**100
    )


def test_the_bootstrap_is_seeded_and_brackets_the_median() -> None:
    values = np.array([3, -1, 4, 1, -5, 9, 2, 6, 5, 3], dtype=float)
    low, high = bootstrap_median_interval(values)
    assert (low, high) == bootstrap_median_interval(values)
    assert low <= np.median(values) <= high and low < high
    assert bootstrap_median_interval(np.full(7, 4.0)) == (4.0, 4.0)


def test_the_interquartile_mean_against_hand_computed_cases_and_scipy() -> None:
    assert interquartile_mean(np.array([1.0, 2.0, 3.0])) == 2.0  # int(0.75) = 0 cut: the mean
    assert interquartile_mean(np.array([100.0, 2.0, 3.0, -50.0])) == 2.5  # cuts -50 and 100
    assert interquartile_mean(np.arange(8.0)) == 3.5  # keeps 2..5
    values = np.random.default_rng(3).normal(size=37)
    assert interquartile_mean(values) == pytest.approx(trim_mean(values, 0.25), abs=1e-15)


def test_the_stratified_bootstrap_is_seeded_and_spreads_with_the_seeds() -> None:
    agree = np.tile(np.arange(20) < 15, (3, 1))  # three seeds solving the same 15 of 20
    low, high = stratified_bootstrap_interval(agree)
    assert (low, high) == stratified_bootstrap_interval(agree)
    assert low < 0.75 < high  # tasks drawn with replacement: a spread around 75 %
    assert stratified_bootstrap_interval(np.ones((3, 20))) == (1.0, 1.0)
    # Seeds that disagree (0 %, 50 %, 100 % of the same tasks) widen the interval past
    # the one of three seeds at 50 %, as a pooled interval would not.
    disagree = np.array([np.zeros(20), np.arange(20) < 10, np.ones(20)])
    half = np.tile(np.arange(20) < 10, (3, 1))
    wide, narrow = stratified_bootstrap_interval(disagree), stratified_bootstrap_interval(half)
    assert wide[1] - wide[0] > 1.5 * (narrow[1] - narrow[0])


def _record(suite: str, controller: str, seed: int, success: bool, iterations: int) -> dict:
    return {
        "env": "pkm_gym/Puma560EyeToHand-v0",
        "env_kwargs": {"n_joints": 3},
        "suite": suite,
        "controller": controller,
        "seed": seed,
        "success": success,
        "iterations": iterations,
        "final_px": 0.5 if success else 20.0,
        "errors_px": [50.0, 0.5 if success else 20.0],
        "joint_path_rad": 0.4,
        "jacobian_cosines": None,
        "wall_ms_per_step": 1.0,
        "failure": None if success else "timeout",
        "phases": [],
        "events": [],
    }


def _paired_records() -> list[dict]:
    """Ten seeds: the reference solves 0-8, "b" solves 0-4 (in one step more) and 9, "c"
    runs seeds 5-9 only, solving none."""
    reference = [_record("s", "ref", seed, seed < 9, 10 + seed) for seed in range(10)]
    other = [_record("s", "b", seed, seed < 5 or seed == 9, 11 + seed) for seed in range(10)]
    partial = [_record("s", "c", seed, False, 200) for seed in range(5, 10)]
    return reference + other + partial


def test_paired_comparisons_against_the_suites_first_controller() -> None:
    b, c = paired_comparisons(_paired_records())
    assert (b.reference, b.other) == ("ref", "b")
    assert (b.both, b.only_reference, b.only_other, b.neither) == (5, 4, 1, 0)
    assert b.p_value == mcnemar_exact(4, 1) == 0.375  # 2 (1 + 5) / 32
    assert b.median_iteration_difference == 1.0 and b.interval == (1.0, 1.0)
    assert (c.other, c.tasks, c.only_reference, c.neither) == ("c", 5, 4, 1)
    assert c.median_iteration_difference is None and c.interval is None


def test_summary_md_lists_the_paired_comparisons_after_the_table() -> None:
    records = _paired_records()
    text = summary_document(records, summarise(records))
    section = text[text.index("## Paired comparisons") :]
    assert text.index("| suite |") < text.index("## Paired comparisons")
    assert (
        "- `b` against `ref`, 10 tasks: both solved 5, only `b` 1, only `ref` 4, neither 0; "
        "McNemar p = 0.38; iterations `b` less `ref` where both solved: median +1 [+1, +1]"
    ) in section
    assert "- `c` against `ref`, 5 tasks:" in section and "no task both solved" in section
    assert not any(line.startswith("|") for line in section.splitlines())  # one table only


def test_summary_csv_keeps_its_columns_and_adds_the_bounds() -> None:
    records = _paired_records()
    rows = summarise(records)
    parsed = list(csv.DictReader(io.StringIO(summary_csv(rows))))
    header = list(parsed[0])
    assert header[:20] == [
        "suite",
        "controller",
        "episodes",
        "success_rate",
        "median_iterations",
        "p90_iterations",
        "reached_success_px",
        "final_at_1px",
        "final_at_2px",
        "final_at_5px",
        "final_at_10px",
        "median_final_px",
        "p90_final_px",
        "median_joint_path_rad",
        "median_jacobian_cosine",
        "wall_ms_per_step",
        "act_ms_per_step",
        "env_ms_per_step",
        "privileged_ms_per_step",
        "failures",
    ]
    assert header == COLUMNS
    reference = parsed[0]
    assert float(reference["success_rate"]) == 0.9
    low, high = wilson_interval(9, 10)
    assert float(reference["success_rate_low"]) == pytest.approx(low)
    assert float(reference["success_rate_high"]) == pytest.approx(high)
    for rate in ("reached_success_px", "final_at_1px", "final_at_10px"):
        assert {f"{rate}_low", f"{rate}_high"} <= set(reference)


def test_pose_columns_and_records_older_than_them(tmp_path) -> None:
    new = [
        _record("s", "ref", seed, True, 10)
        | {"final_position_error_mm": 10.0 * seed, "final_orientation_error_deg": 0.5 * seed}
        for seed in range(11)
    ]
    failed = _record("s", "ref", 11, False, 200) | {
        "final_position_error_mm": 900.0,
        "final_orientation_error_deg": 90.0,
    }
    (row,) = summarise([*new, failed])
    assert row["median_solved_position_mm"] == 50.0  # the solved episodes only
    assert row["p90_solved_position_mm"] == pytest.approx(90.0)
    assert row["median_solved_orientation_deg"] == 2.5
    assert row["p90_solved_orientation_deg"] == pytest.approx(4.5)

    old = [_record("s", "ref", seed, seed < 2, 10) for seed in range(3)]
    (row,) = write_report(old, tmp_path)
    assert row["median_solved_position_mm"] is None and row["p90_solved_orientation_deg"] is None
    line = next(
        x for x in (tmp_path / "summary.md").read_text().splitlines() if x.startswith("| s |")
    )
    assert "| 67% [21-94] |" in line and "| - | - | - | - |" in line
    assert not (tmp_path / "pose_vs_threshold.png").exists()
    write_report(new, tmp_path)
    assert (tmp_path / "pose_vs_threshold.png").read_bytes()[:4] == b"\x89PNG"
