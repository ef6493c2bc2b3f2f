"""``pkm-gym demo``: one PKM episode on the 6-joint PUMA 560 with the fixed camera,
written as a video, an error plot and a Jacobian-tracking plot (report Figure 3.4)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pkm_gym.files.atomic_files import write_text_atomic

from ..analysis.episode_plots import plot_episode_error, plot_tangents
from ..harness.suites import LOCAL_TASKS, Suite
from .video_episode import pose_text, record_video

DEMO_SUITE = Suite("pkm_gym/Puma560EyeToHand-v0", {"n_joints": 6, **LOCAL_TASKS}, (1,))


def run_demo(
    out_dir: Path, seed: int = 1, gif: bool = False, fps: float | None = None
) -> dict[str, Any]:
    """Write demo.mp4 (and demo.gif with ``gif``), demo_error.png,
    demo_jacobian_tracking.png and demo_episode.json into ``out_dir``; the videos at
    ``fps`` frames per second (None: the env's)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    record = record_video(DEMO_SUITE, "pkm", seed, out_dir / "demo.mp4", fps)
    if gif:
        record_video(DEMO_SUITE, "pkm", seed, out_dir / "demo.gif", fps or 10)
    record = {"env": DEMO_SUITE.env_id, "env_kwargs": DEMO_SUITE.env_kwargs, **record}
    plot_episode_error(record, out_dir / "demo_error.png")
    if "tangents" in record:
        plot_tangents(record, out_dir / "demo_jacobian_tracking.png")
    write_text_atomic(out_dir / "demo_episode.json", json.dumps(record) + "\n")
    return record


def describe(record: dict[str, Any], out_dir: Path) -> str:
    """A few lines for the terminal: the outcome, its final RMS image error (px) and the
    hand's final pose error behind it (mm, deg), events, Jacobian tracking, files."""
    explored = record["phases"].count("explore")
    cosines = [c for c in record["jacobian_cosines"] or [] if c is not None]
    position, orientation = record["final_position_error_mm"], record["final_orientation_error_deg"]
    pose = "" if position is None else f", pose error {pose_text(position, orientation)}"
    lines = [
        f"{record['suite']}, controller {record['controller']}, seed {record['seed']}",
        f"  {'solved' if record['success'] else 'failed: ' + str(record['failure'])} in "
        f"{record['iterations']} iterations ({explored} exploring), "
        f"final error {record['final_px']:.2f} px{pose} (start {record['errors_px'][0]:.1f} px)",
        f"  events: {', '.join(f'{e} at {i}' for i, e in record['events']) or 'none'}",
    ]
    if cosines:
        lines.append(
            f"  estimated vs exact J u: median cosine {sorted(cosines)[len(cosines) // 2]:.3f}"
        )
    if "video" in record:
        video = record["video"]
        lines.append(
            f"  demo.mp4: {video['frames']} frames at {video['fps']:g} fps, "
            f"{video['seconds']:.1f} s (first and last frames held)"
        )
    lines.append(f"  wrote {', '.join(sorted(p.name for p in out_dir.glob('demo*')))} in {out_dir}")
    return "\n".join(lines)
