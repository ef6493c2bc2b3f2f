"""The RL learning-curve figure's data (benchmarks.learning.rl_curves): episode rates
per bin of env steps, families of seeds, the runs of a cell, the held-out points."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from pkm_gym.benchmarks.learning.rl_curves import (
    CELLS,
    Cell,
    episode_rates,
    family,
    heldout_points,
    rl_runs,
)
from pkm_gym.controllers.learning.sb3_outputs import CURVE_COLUMNS
from pkm_gym.controllers.models.shipped_models import MODELS_DIR

SUMMARY = Path(__file__).resolve().parents[1] / "docs" / "learned" / "heldout" / "summary.csv"


def _curve(path: Path, rows: list[tuple[int, int]]) -> Path:
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(CURVE_COLUMNS)
        writer.writerows((steps, -1.0, 200, ok) for steps, ok in rows)
    return path


def test_episode_rates_are_the_share_of_successes_in_each_bin(tmp_path: Path) -> None:
    rows = [(50, 0), (100, 1), (150, 1), (320, 1), (390, 0), (400, 0)]
    steps, rates = episode_rates(_curve(tmp_path / "c.csv", rows), bin_steps=100)
    # bins (0, 100], (100, 200], (300, 400]; (200, 300] has no episode and is left out
    np.testing.assert_array_equal(steps, [100, 200, 400])
    np.testing.assert_allclose(rates, [0.5, 1.0, 1 / 3])
    with pytest.raises(ValueError, match="no episodes"):
        episode_rates(_curve(tmp_path / "empty.csv", []))


def test_a_family_is_its_seeds_together() -> None:
    assert family("sb3:puma560_eye_to_hand_6j_sac_2m_s2") == "sb3:puma560_eye_to_hand_6j_sac_2m"
    assert family("puma560_eye_to_hand_6j_dagger") == "puma560_eye_to_hand_6j_dagger"
    assert family("pkm") == "pkm"


def _run(models: Path, name: str, algo: str, env_id: str, n_joints: int, steps: int) -> None:
    folder = models / name
    folder.mkdir()
    record = {"algo": algo, "env_id": env_id, "env_kwargs": {"n_joints": n_joints}}
    (folder / "training.json").write_text(json.dumps(record | {"steps_done": steps}))


def test_a_cell_holds_its_rl_budget_runs_only(tmp_path: Path) -> None:
    e2h, eih = CELLS[1].env_id, CELLS[2].env_id
    _run(tmp_path, "sac_s0", "sbx-sac", e2h, 6, 2_000_000)
    _run(tmp_path, "sac_s1", "sbx-sac", e2h, 6, 2_000_000)
    _run(tmp_path, "ppo_s0", "ppo", e2h, 6, 2_015_232)
    _run(tmp_path, "short_s0", "sac", e2h, 6, 100_000)  # a study, not a budget run
    _run(tmp_path, "dagger_s0", "dagger", e2h, 6, 2_000_000)  # not RL
    _run(tmp_path, "three_s0", "ppo", e2h, 3, 2_000_000)  # another cell
    _run(tmp_path, "wrist_s0", "ppo", eih, 6, 2_000_000)
    runs = rl_runs(tmp_path, Cell(e2h, 6))
    assert {name: [f.name for f in folders] for name, folders in runs.items()} == {
        "sb3:ppo": ["ppo_s0"],
        "sb3:sac": ["sac_s0", "sac_s1"],
    }


def test_every_shipped_rl_run_brings_its_curve_to_its_budget() -> None:
    for cell in CELLS:
        for folders in rl_runs(MODELS_DIR, cell).values():
            for folder in folders:
                record = json.loads((folder / "training.json").read_text())
                steps, _ = episode_rates(folder / "learning_curve.csv")
                # the last bin holds the last episodes, within a bin of the budget
                assert record["steps_done"] - 100_000 <= steps[-1] <= record["steps_done"] + 100_000


def test_the_heldout_points_group_seeds_of_the_summary() -> None:
    points = heldout_points(SUMMARY, CELLS[1].suite, "final_at_1px")
    assert len(points["jacobian-net:puma560_eye_to_hand_6j"]) == 3
    assert len(points["sb3:puma560_eye_to_hand_6j_ppo_2m"]) == 3
    assert len(points["pkm"]) == 1 and 0.0 <= points["pkm"][0] <= 1.0
    assert CELLS[0].suite == "Puma560EyeToHand 3j held-out"
