"""The benchmark harness, its CLI, episode videos and the demo, as a user runs them."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest
from conftest import decode_video

from pkm_gym.benchmarks.harness.episode import split_controller_list
from pkm_gym.benchmarks.harness.session import bench
from pkm_gym.benchmarks.harness.suites import Suite, ad_hoc_suite, get_suite, parse_seeds
from pkm_gym.benchmarks.media.video_episode import record_video
from pkm_gym.benchmarks.records import EPISODES, TIMING_FIELDS, read_records
from pkm_gym.cli import main
from pkm_gym.files.video import MIN_FPS, MIN_SECONDS, MOTION_S, STRIP_PX

EPISODE_KEYS = {
    "env",
    "env_kwargs",
    "controller",
    "seed",
    "success",
    "iterations",
    "final_px",
    "joint_path_rad",
    "failure",
    "wall_ms_per_step",
    "errors_px",
    "jacobian_cosines",
}
SMALL = Suite(
    "pkm_gym/Puma560EyeToHand-v0",
    {"n_joints": 3, "start_within_rad": 0.5},
    (0, 1, 2),
    controllers=("pkm", "ibvs-goal"),
)


def test_controller_lists_split() -> None:
    assert split_controller_list("pkm[law=gradient,gain=2],broyden, sb3:a/b.zip") == [
        "pkm[law=gradient,gain=2]",
        "broyden",
        "sb3:a/b.zip",
    ]


def test_seeds_and_ad_hoc_suites_parse() -> None:
    assert parse_seeds("0-3,7") == (0, 1, 2, 3, 7)
    for bad in ("a-b", "", "-3"):
        with pytest.raises(ValueError, match="seeds"):
            parse_seeds(bad)
    with pytest.raises(ValueError, match="unknown env"):
        ad_hoc_suite("pkm_gym/Nope-v0", "", "0")
    with pytest.raises(ValueError, match="not valid JSON"):
        ad_hoc_suite("pkm_gym/Puma560EyeToHand-v0", "{n_joints: 3}", "0")


def test_one_and_two_workers_give_the_same_episodes(tmp_path) -> None:
    runs = []
    for workers in (1, 2):
        bench(tmp_path / str(workers), [SMALL], workers=workers, progress=False)
        records = read_records(tmp_path / str(workers) / EPISODES)
        runs.append([{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in records])
    assert runs[0] == runs[1]
    assert [(r["suite"], r["controller"], r["seed"]) for r in runs[0]] == [
        (SMALL.name, spec, seed) for spec in SMALL.controllers for seed in SMALL.seeds
    ]


def test_smoke_suite_from_the_command_line(tmp_path, capsys) -> None:
    out = tmp_path / "smoke"
    assert main(["bench", "--suite", "smoke", "--out", str(out), "--workers", "1", "--quiet"]) == 0
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    for record in records:
        assert set(record) >= EPISODE_KEYS
        assert isinstance(record["success"], bool) and record["iterations"] >= 1
        assert record["success"] == (record["failure"] is None)
        assert len(record["errors_px"]) == record["iterations"] + 1
    with open(out / "summary.csv") as file:
        rows = list(csv.DictReader(file))
    expected = split_controller_list("pkm,pkm[law=gradient],broyden,ibvs-exact,ibvs-goal")
    expected += list(get_suite("smoke")[0].extra_controllers)
    assert [row["controller"] for row in rows] == expected
    episodes = {c: [r for r in records if r["controller"] == c] for c in expected}
    for row in rows:
        solved = [r for r in episodes[row["controller"]] if r["success"]]
        assert float(row["success_rate"]) == len(solved) / len(episodes[row["controller"]])
    assert rows[0]["success_rate"] == "1.0"  # pkm on easy tasks
    for plot in ("error_vs_iteration.png", "success_vs_budget.png", "jacobian_tracking.png"):
        assert cv2.imread(str(out / plot)) is not None
    assert "| pkm |" in (out / "summary.md").read_text()
    assert "episodes in" in capsys.readouterr().out


def test_bad_controller_fails_before_writing(tmp_path, capsys) -> None:
    out = tmp_path / "bench"
    with pytest.raises(SystemExit):
        main(["bench", "--suite", "smoke", "--controllers", "pkm,nope", "--out", str(out)])
    assert "unknown controller 'nope'" in capsys.readouterr().err
    assert not (out / "episodes.jsonl").exists()
    with pytest.raises(SystemExit):
        main(["bench", "--suite", "smoke", "--seeds", "0-3", "--out", str(out)])


def _bright_pixels(band: np.ndarray) -> int:
    return int(np.count_nonzero(band.max(axis=2) > 200))


@pytest.mark.parametrize("fps", [None, 30.0])
def test_video_holds_every_step_titled_and_lasts_long_enough(tmp_path, fps) -> None:
    path = tmp_path / "episode.mp4"
    kwargs = {"n_joints": 3, "start_within_rad": 0.3, "image_size": [320, 240]}
    suite = Suite("pkm_gym/Puma560EyeToHand-v0", kwargs)
    record = record_video(suite, "ibvs-exact", 0, path, fps)
    frames, _ = decode_video(path)
    video = record["video"]
    steps = record["iterations"] + 1
    assert len(frames) == video["frames"] > steps  # every step, the first and last held
    slowed = max(MIN_FPS, min(20, steps / MOTION_S))  # a short episode, slowed
    assert video["fps"] == pytest.approx(fps or slowed)
    assert video["seconds"] == pytest.approx(len(frames) / video["fps"])
    assert video["seconds"] >= MIN_SECONDS - 1e-9
    capture = cv2.VideoCapture(str(path))
    assert capture.get(cv2.CAP_PROP_FPS) == pytest.approx(video["fps"], rel=1e-3)
    strip = STRIP_PX
    assert frames[0].shape == (strip + 240 + 2 * strip, 640, 3)  # titles, panels, status
    first = frames[0]
    for panel in (first[:strip, :320], first[:strip, 320:]):  # each panel titled
        assert _bright_pixels(panel) > 50
    assert _bright_pixels(first[-2 * strip :]) > 200  # the status line and legend
    assert _bright_pixels(first[strip : strip + 24, :320]) < 20  # no error text on the image


def test_demo_writes_video_plots_and_summary(tmp_path, capsys) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    record = json.loads((out / "demo_episode.json").read_text())
    capture = cv2.VideoCapture(str(out / "demo.mp4"))
    frames = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    assert frames == record["video"]["frames"] > record["iterations"] + 1
    assert frames / capture.get(cv2.CAP_PROP_FPS) >= MIN_SECONDS - 0.01
    for plot in ("demo_error.png", "demo_jacobian_tracking.png"):
        assert cv2.imread(str(out / plot)) is not None
    printed = capsys.readouterr().out
    assert f"in {record['iterations']} iterations" in printed
