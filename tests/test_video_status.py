"""The pose error beside the pixel error: the video's status line and the demo's summary."""

from __future__ import annotations

import numpy as np
import pytest

from pkm_gym.benchmarks.harness.suites import Suite
from pkm_gym.benchmarks.media import video_episode
from pkm_gym.benchmarks.media.demo import describe
from pkm_gym.benchmarks.media.video_episode import pose_text, record_video, status_line


def test_status_line_gives_the_pose_error_in_mm_and_deg() -> None:
    plain = status_line("pkm", 26, "servo", 0.9137)
    assert plain == "pkm   iteration 26   phase servo   RMS image error 0.91 px"
    pose = status_line("pkm", 26, "servo", 0.9137, np.array([0.09912, np.radians(4.42)]))
    assert pose == f"{plain}, pose error 99.1 mm, 4.42 deg"


def test_every_video_frame_says_the_envs_pose_error(tmp_path, monkeypatch) -> None:
    lines: list[str] = []

    def frame(self, status: str) -> np.ndarray:
        lines.append(status)
        return np.zeros((16, 16, 3), np.uint8)

    monkeypatch.setattr(video_episode.EpisodeFrames, "frame", frame)
    suite = Suite("pkm_gym/Puma560EyeToHand-v0", {"n_joints": 3, "start_within_rad": 0.3})
    record = record_video(suite, "ibvs-exact", 0, tmp_path / "episode.gif", 10.0)
    assert len(lines) == record["iterations"] + 1
    final = pose_text(record["final_position_error_mm"], record["final_orientation_error_deg"])
    assert lines[-1].endswith(f"RMS image error {record['final_px']:.2f} px, pose error {final}")
    assert all(", pose error " in line and line.endswith(" deg") for line in lines)


def _record(position_mm: float | None, orientation_deg: float | None) -> dict:
    return {
        "suite": "Puma560EyeToHand 6j",
        "controller": "pkm",
        "seed": 1,
        "success": True,
        "failure": None,
        "iterations": 26,
        "phases": ["servo"] * 26,
        "final_px": 0.91,
        "final_position_error_mm": position_mm,
        "final_orientation_error_deg": orientation_deg,
        "errors_px": [51.9, 0.91],
        "events": [],
        "jacobian_cosines": None,
    }


@pytest.mark.parametrize(
    ("pose", "said"),
    [((99.1, 4.42), "final error 0.91 px, pose error 99.1 mm, 4.42 deg (start 51.9 px)"),
     ((None, None), "final error 0.91 px (start 51.9 px)")],
)  # fmt: skip
def test_the_demo_summary_gives_the_pose_error_where_the_record_has_it(
    tmp_path, pose, said
) -> None:
    assert said in describe(_record(*pose), tmp_path)
