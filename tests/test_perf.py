"""``pkm-gym perf --quick``: runs every case and writes the JSON schema the README and
the issue notes are built from (no wall-clock thresholds here: figures only)."""

from __future__ import annotations

import json

import pytest

from pkm_gym.benchmarks.checks.perf import PUMA, TARGETS, cases
from pkm_gym.benchmarks.checks.staggered import staggered_vector, still_runner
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


def test_perf_runs_the_named_cases_and_their_targets_only(tmp_path) -> None:
    out = tmp_path / "perf.json"
    args = ["perf", "--quick", "--quiet", "--repeats", "1", "--out", str(out)]
    assert main([*args, "--case", "env_step", "--case", "reacher"]) == 0
    result = json.loads(out.read_text())
    assert list(result["cases"]) == ["env_step", "reacher"]
    assert list(result["targets"]) == ["env_vs_reacher"]
    assert len(result["cases"]["reacher"]["rates_per_s"]) == 1


def test_perf_refuses_an_unknown_case(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["perf", "--case", "warp_drive", "--out", str(tmp_path / "p.json")])
    assert exit_info.value.code == 2
    assert "unknown perf cases ['warp_drive']" in capsys.readouterr().err


def test_staggered_clocks_spread_and_the_still_batch_never_resets() -> None:
    env, _ = staggered_vector(PUMA, 64, max_episode_steps=20)
    assert len(set(env.unwrapped.steps.tolist())) >= 10  # clocks of 0..19 steps
    counts: list[int] = []
    still_runner(PUMA, 64, counts)(64 * 30)
    assert counts == [0, 64 * 30]
