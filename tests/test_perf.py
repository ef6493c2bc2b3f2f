"""``pkm-gym perf --quick``: runs every case and writes the JSON schema the README and
the issue notes are built from (no wall-clock thresholds here: figures only)."""

from __future__ import annotations

import json

import pytest
from pkm_gym.benchmarks.perf import TARGETS, cases

from pkm_gym.cli import main


@pytest.mark.slow
def test_quick_perf_writes_every_case_and_target(tmp_path, capsys) -> None:
    out = tmp_path / "perf.json"
    assert main(["perf", "--quick", "--quiet", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert set(result) == {"machine", "quick", "repeats", "cases", "targets"}
    assert result["quick"] is True
    assert list(result["cases"]) == [case.name for case in cases()]
    for case in result["cases"].values():
        assert len(case["rates_per_s"]) == result["repeats"]
        assert case["rate_per_s"] > 0
        assert abs(case["us_per_unit"] * case["rate_per_s"] - 1e6) < 1e-3 * 1e6
    for name, (top, bottom, target, _) in TARGETS.items():
        entry = result["targets"][name]
        ratio = result["cases"][top]["rate_per_s"] / result["cases"][bottom]["rate_per_s"]
        assert abs(entry["ratio"] - ratio) < 1e-12 * ratio
        assert entry["met"] == (ratio >= target)
    assert "| env.step rate / Reacher-v5 rate |" in capsys.readouterr().out
