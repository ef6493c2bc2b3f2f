"""The precision columns of bench summaries: final-step success at 1, 2, 5 and 10 px,
first contact with ``success_px``, median and p90 final error; the threshold plot."""

from __future__ import annotations

from pathlib import Path

import pytest

from pkm_gym.benchmarks.analysis.report import (
    THRESHOLDS_PX,
    plot_success_vs_threshold,
    precision,
    summarise,
    summary_markdown,
)


def _record(errors: list[float] | None, success_px: float = 1.0) -> dict:
    return {
        "suite": "s",
        "controller": "c",
        "seed": 0,
        "success": bool(errors) and errors[-1] <= success_px,
        "iterations": len(errors or []),
        "final_px": errors[-1] if errors else None,
        "errors_px": errors or [],
        "joint_path_rad": None,
        "jacobian_cosines": None,
        "wall_ms_per_step": None,
        "failure": None if errors else "crashed",
        "env_kwargs": {"success_px": success_px},
    }


def test_final_step_thresholds_and_first_contact() -> None:
    records = [
        _record([50.0, 0.5]),  # ends within 1 px
        _record([50.0, 0.9, 4.0]),  # touched 1 px, ends at 4 px
        _record([50.0, 9.0]),
        _record([50.0, 30.0]),
    ]
    row = precision(records)
    assert row["final_at_1px"] == 0.25
    assert row["final_at_2px"] == 0.25
    assert row["final_at_5px"] == 0.5
    assert row["final_at_10px"] == 0.75
    assert row["reached_success_px"] == 0.5
    assert row["median_final_px"] == pytest.approx(6.5)
    assert row["p90_final_px"] == pytest.approx(9.0 + 0.7 * 21.0)


def test_first_contact_uses_the_suites_threshold_and_crashes_count_as_misses() -> None:
    records = [_record([50.0, 4.0, 8.0], success_px=5.0), _record(None, success_px=5.0)]
    row = precision(records)
    assert row["reached_success_px"] == 0.5
    assert row["final_at_10px"] == 0.5
    assert row["median_final_px"] == 8.0


def test_summary_carries_the_columns(tmp_path: Path) -> None:
    records = [_record([50.0, 0.5]), _record([50.0, 3.0])]
    (row,) = summarise(records)
    assert [row[f"final_at_{t:g}px"] for t in THRESHOLDS_PX] == [0.5, 0.5, 1.0, 1.0]
    table = summary_markdown([row])
    assert "final <= 5 px" in table.splitlines()[0]
    assert "| 50% [9-91] | 50% [9-91] | 100% [34-100] | 100% [34-100] |" in table  # Wilson 95 %
    path = tmp_path / "threshold.png"
    plot_success_vs_threshold(records, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_timing_split_columns_and_records_older_than_them() -> None:
    timed = [
        _record([5.0, 0.5])
        | {
            "wall_ms_per_step": 3.0,
            "act_ms_per_step": 1.0,
            "env_ms_per_step": 2.0,
            "privileged_ms_per_step": 1.5,
        },
        _record([5.0, 0.5])
        | {
            "wall_ms_per_step": 5.0,
            "act_ms_per_step": 3.0,
            "env_ms_per_step": 2.0,
            "privileged_ms_per_step": 0.5,
        },
    ]
    (row,) = summarise(timed + [_record([5.0, 0.5])])  # the last: an older record
    assert row["act_ms_per_step"] == 2.0
    assert row["env_ms_per_step"] == 1.0  # the env's step less its privileged analysis
    assert row["privileged_ms_per_step"] == 1.0
    assert "| privileged ms |" in summary_markdown([row]).splitlines()[0] + " |"


def test_an_infinite_start_radius_is_written_as_null() -> None:
    import json

    from pkm_gym.benchmarks.harness.jobs import header
    from pkm_gym.benchmarks.harness.suites import Suite

    suite = Suite("pkm_gym/Puma560EyeToHand-v0", {"start_within_rad": float("inf")}, (0,))
    text = json.dumps(header(suite, "pkm", 0), allow_nan=False)
    assert json.loads(text)["env_kwargs"] == {"start_within_rad": None}
