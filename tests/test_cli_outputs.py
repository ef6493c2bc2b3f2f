"""What ``pkm-gym`` commands write: every one creates the folders its output needs and
refuses an existing file or a folder that holds files, in one wording, unless
``--force``; and the small print of their messages (plurals, fps help, train's summary)."""

from __future__ import annotations

import json
import re

import pytest
from PIL import Image

from pkm_gym.cli import main
from pkm_gym.cli.arguments import FPS_HELP
from pkm_gym.cli.outputs import count
from pkm_gym.cli.train.shared import train_summary

ENV = "pkm_gym/Puma560EyeToHand-v0"
TASK = ["--env", ENV, "--env-kwargs", '{"n_joints": 3}']
EASY = ["--env", ENV, "--env-kwargs", '{"n_joints": 3, "start_within_rad": 0.3}']

# Each command that writes, with arguments that make it write --out, and its output:
# a file name, or a folder (a bench folder holding a run also offers --resume).
WRITERS = [
    (["render-model", "--size", "64", "48"], "out.png"),
    (["goal-image", *TASK], "out.png"),
    (["video", *TASK], "out.mp4"),
    (["perf", "--quick", "--quiet"], "out.json"),
    (["demo"], "folder"),
    (["figures", "--quick"], "folder"),
    (["train", "--algo", "jacobian", *TASK, "--steps", "10", "--quiet"], "folder"),
    (["servo", *TASK, "--seeds", "0", "--quiet"], "folder"),
    (["bench", *TASK, "--seeds", "0", "--quiet"], "run"),
]


@pytest.mark.parametrize(("arguments", "output"), WRITERS, ids=[w[0][0] for w in WRITERS])
def test_every_writing_command_refuses_what_is_there_in_one_wording(
    tmp_path, capsys, arguments, output
) -> None:
    out = tmp_path / ("out" if output in ("folder", "run") else output)
    if output in ("folder", "run"):
        out.mkdir()
        kept = out / ("run.json" if output == "run" else "notes.txt")
        kept.write_text('{"tool": "pkm-gym bench"}' if output == "run" else "mine")
    else:
        out.write_text("mine")
        kept = out
    before = kept.read_text()
    with pytest.raises(SystemExit) as exit_info:
        main([*arguments, "--out", str(out)])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip()
    start = f"pkm-gym {arguments[0]}: error: --out {out}"
    if output == "run":
        wanted = (
            f"{start} is not empty: give a new or empty folder, --resume {out} to finish "
            "its run, or --force to write over it"
        )
    elif output == "folder":
        wanted = f"{start} is not empty: give a new or empty folder, or --force to write over it"
    else:
        wanted = f"{start} exists: give a new file, or --force to replace it"
    assert error == wanted
    assert kept.read_text() == before and len(list(tmp_path.rglob("*"))) == 1 + (out != kept)


def test_outputs_get_their_folders_and_force_replaces_them(tmp_path, capsys) -> None:
    picture = tmp_path / "new" / "deeper" / "view.png"
    argv = ["render-model", "--size", "64", "48", "--out", str(picture)]
    assert main(argv) == 0 and picture.is_file()
    with pytest.raises(SystemExit):
        main(argv)
    assert main([*argv, "--force"]) == 0
    capsys.readouterr()
    goal = tmp_path / "try" / "goal.png"
    with pytest.raises(SystemExit):
        main(["goal-image", *TASK, "--out", str(goal), "--start", str(goal)])
    assert "name the same file" in capsys.readouterr().err and not goal.parent.exists()


def test_a_video_into_a_new_folder_reports_the_frames_its_gif_holds(tmp_path, capsys) -> None:
    out = tmp_path / "vids" / "x.gif"  # vids/ does not exist
    argv = ["video", *EASY, "--controller", "ibvs-exact", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    frames, fps, seconds = re.search(
        r"\((\d+) frames at ([\d.]+) fps, ([\d.]+) s\)", printed
    ).groups()
    with Image.open(out) as gif:
        assert gif.n_frames == int(frames)
        delays = []
        for index in range(gif.n_frames):
            gif.seek(index)
            delays.append(gif.info["duration"])
    assert sum(delays) / 1000 == pytest.approx(float(seconds), abs=0.05)
    assert main([*argv, "--fps", "12", "--force"]) == 0  # --fps wins over the slowing
    assert "at 12 fps" in capsys.readouterr().out


def test_counts_are_singular_for_one() -> None:
    assert [count(n, "episode") for n in (0, 1, 2)] == [
        "0 episodes",
        "1 episode",
        "2 episodes",
    ]


def test_the_fps_help_gives_the_video_modules_numbers() -> None:
    from pkm_gym.envs.pkm_env import PKMEnv
    from pkm_gym.files.video import HOLD_FIRST_S, HOLD_LAST_S, MIN_FPS, MIN_SECONDS, MOTION_S

    text = FPS_HELP
    natural = PKMEnv.metadata["render_fps"]
    assert f"the env's {natural}," in text and f"at {natural} fps" in text
    assert f"fill {MOTION_S:g} s" in text and f"({MIN_FPS:g} fps at the slowest)" in text
    assert f"held {HOLD_FIRST_S:g} s" in text and f"last at least {HOLD_LAST_S:g} s" in text
    assert f"lasts at least {MIN_SECONDS:g} s" in text and "kept as given" in text


def test_train_prints_json_numbers_and_the_files_sb3_folder_loads(tmp_path) -> None:
    pytest.importorskip("stable_baselines3")
    from pkm_gym.controllers.learning.training import TrainResult
    from pkm_gym.controllers.models.policy_files import DESCRIPTION_FILE, WEIGHTS_FILE

    for name in ("model.zip", DESCRIPTION_FILE, WEIGHTS_FILE):
        (tmp_path / name).write_text("")
    result = TrainResult(
        folder=tmp_path,
        model=tmp_path / "model.zip",
        vecnormalize=None,
        learning_curve_csv=tmp_path / "learning_curve.csv",
        learning_curve_png=tmp_path / "learning_curve.png",
        metadata=tmp_path / "training.json",
        steps_done=1000,
        wall_s=190.7,
        episodes=12,
        final_success_rate=0.25,
    )
    summary = json.loads(json.dumps(train_summary(result)))
    assert (summary["steps_done"], summary["wall_s"], summary["episodes"]) == (1000, 190.7, 12)
    assert summary["final_success_rate"] == 0.25 and summary["vecnormalize"] is None
    assert summary["controller"] == f"sb3:{tmp_path}"
    assert summary["controller_files"] == [
        str(tmp_path / DESCRIPTION_FILE),
        str(tmp_path / WEIGHTS_FILE),
    ]
    (tmp_path / "vecnormalize.json").write_text("{}")
    assert train_summary(result)["controller_files"][-1] == str(tmp_path / "vecnormalize.json")
