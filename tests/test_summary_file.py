"""summary.csv read back into summary rows (benchmarks.summary_file): the report's own
rows round-trip, an older file without the interval columns gets them from its counts,
and a file that is not a summary is refused naming itself."""

from __future__ import annotations

import pytest

from pkm_gym.benchmarks.analysis.report import COLUMNS, RATE_COLUMNS, summarise, summary_csv
from pkm_gym.benchmarks.analysis.statistics import wilson_interval
from pkm_gym.benchmarks.analysis.summary_file import read_summary_csv


def _record(controller: str, seed: int, success: bool) -> dict:
    return {
        "suite": "S",
        "env": "pkm_gym/Puma560EyeToHand-v0",
        "env_kwargs": {},
        "controller": controller,
        "seed": seed,
        "success": success,
        "iterations": 12 if success else 200,
        "final_px": 0.5 if success else 30.0,
        "errors_px": [40.0, 0.5 if success else 30.0],
        "joint_path_rad": 1.5,
        "jacobian_cosines": [0.9],
        "failure": None if success else "timeout",
        "wall_ms_per_step": 1.0,
        "final_position_error_mm": 3.0,
        "final_orientation_error_deg": 0.5,
    }


def test_the_reports_rows_come_back_as_they_were(tmp_path) -> None:
    rows = summarise([_record(name, s, s < 7) for name in ("pkm", "broyden") for s in range(10)])
    (tmp_path / "summary.csv").write_text(summary_csv(rows))
    back = read_summary_csv(tmp_path / "summary.csv")
    assert len(back) == len(rows)
    for row, again in zip(rows, back, strict=True):
        for column in COLUMNS:
            if isinstance(row[column], float):
                assert again[column] == pytest.approx(row[column], rel=1e-12)
            else:
                assert again[column] == row[column]


def test_an_older_summary_gets_its_intervals_from_the_counts(tmp_path) -> None:
    old = ["suite", "controller", "episodes", *RATE_COLUMNS, "median_final_px", "failures"]
    values = ["S", "pkm", "10", *["0.7"] * len(RATE_COLUMNS), "0.81", "timeout 3"]
    (tmp_path / "summary.csv").write_text(",".join(old) + "\n" + ",".join(values) + "\n")
    (row,) = read_summary_csv(tmp_path / "summary.csv")
    assert (row["success_rate_low"], row["success_rate_high"]) == wilson_interval(7, 10)
    assert row["episodes"] == 10 and row["failures"] == "timeout 3"
    assert row["median_solved_position_mm"] is None and row["median_final_px"] == 0.81


def test_a_file_that_is_not_a_summary_is_refused_by_name(tmp_path) -> None:
    path = tmp_path / "summary.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="summary.csv: not a bench summary.csv"):
        read_summary_csv(path)
    path.write_text(summary_csv(summarise([_record("pkm", 0, True)])).replace(",1,", ",one,", 1))
    with pytest.raises(ValueError, match=r"summary.csv:2: "):
        read_summary_csv(path)
