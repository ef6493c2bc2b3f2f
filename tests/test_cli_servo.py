"""``pkm-gym servo`` on an image folder with a dry-run arm and on the simulated path, and
``pkm-gym replay`` of what they wrote."""

from __future__ import annotations

import json

import cv2
import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.cli import main
from pkm_gym.hardware.simulated import SimulatedScene

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
KWARGS = {"n_joints": 3, "start_within_rad": 1.0, "features": "image"}


@pytest.fixture(scope="module")
def camera_folder(tmp_path_factory):
    """Six frames of a simulated arm moving, and the goal frame, as PNG files."""
    folder = tmp_path_factory.mktemp("camera")
    env = gym.make(ENV_ID, **KWARGS)
    scene = SimulatedScene(env, 0)
    for index in range(6):
        frame = scene.camera.read().frame
        cv2.imwrite(str(folder / f"f{index:03d}.png"), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        scene.arm.move_joints(np.full(3, 0.02))
    goal = env.unwrapped.frames.feature_frame(env.unwrapped._goal_data)
    cv2.imwrite(str(folder.parent / "goal.png"), cv2.cvtColor(goal, cv2.COLOR_RGB2BGR))
    env.close()
    return folder


def test_servo_on_an_image_folder_logs_commands_frames_and_a_replayable_record(
    camera_folder, tmp_path, capsys
) -> None:
    out = tmp_path / "run"
    goal = camera_folder.parent / "goal.png"
    argv = ["servo", "--camera", str(camera_folder), "--goal", str(goal), "--joints", "3"]
    assert main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "1 episode of pkm on" in printed and "the arm did not move: frames only" in printed
    assert "sent 6 commands" in printed and "solved" not in printed
    (record,) = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert record["failure"] == "source_ended" and record["iterations"] == 6
    assert record["steps"]["actions"]["shape"] == [5, 3]  # the sixth led to no frame
    assert len(list((out / "frames").glob("step_*.png"))) == 6
    assert main(["replay", str(out)]) == 0
    assert "5/5 actions identical" in capsys.readouterr().out


def test_the_dry_run_arm_starts_at_the_angles_q_gives_in_degrees(camera_folder, tmp_path):
    from pkm_gym.benchmarks.harness.step_log import unpack

    out, goal = tmp_path / "q", camera_folder.parent / "goal.png"
    argv = ["servo", "--camera", str(camera_folder), "--goal", str(goal), "--joints", "3"]
    assert main([*argv, "--q", "10,-20,30", "--out", str(out)]) == 0
    record = json.loads((out / "episodes.jsonl").read_text())
    np.testing.assert_allclose(unpack(record["steps"]["q"])[0], np.radians([10, -20, 30]))


def test_servo_through_the_simulated_path_and_its_usage_errors(tmp_path, capsys) -> None:
    out = tmp_path / "sim"
    argv = ["servo", "--env", ENV_ID, "--env-kwargs", json.dumps(KWARGS), "--seeds", "0-1"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    assert "2 episodes of pkm" in capsys.readouterr().out
    one = ["servo", "--env", ENV_ID, "--env-kwargs", json.dumps(KWARGS), "--seeds", "1"]
    assert main([*one, "--out", str(out), "--quiet", "--force"]) == 0  # replaced, not appended
    assert "1 episode of pkm: " in capsys.readouterr().out
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 1
    with pytest.raises(SystemExit) as exit_info:
        main(["servo", "--camera", "0", "--out", str(tmp_path / "new")])
    assert exit_info.value.code == 2
    assert "--camera needs --goal" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["servo", "--camera", "0", "--env", ENV_ID, "--out", str(out)])
    assert "give --camera" in capsys.readouterr().err
    assert main(["replay", str(out), "--controller", "ibvs-exact"]) == 1  # skipped: status 1
    assert "skipped, ibvs-exact reads privileged info" in capsys.readouterr().out
    assert main(["replay", str(out), "--controller", "ibvs-exact", "--allow-skip"]) == 0
    assert "skipped, ibvs-exact reads privileged info" in capsys.readouterr().out


def test_the_hardware_docs_try_runs_from_a_goal_image_and_a_start_frame(tmp_path, capsys) -> None:
    goal, start = tmp_path / "try" / "goal.png", tmp_path / "try" / "frames" / "start.png"
    task = ["--env", ENV_ID, "--seed", "3"]
    assert main(["goal-image", *task, "--out", str(goal), "--start", str(start)]) == 0
    printed = capsys.readouterr().out
    assert f"pkm-gym servo --camera {start.parent} --goal {goal} --joints 6" in printed
    out = tmp_path / "try" / "servo"
    argv = ["servo", "--camera", str(start.parent), "--goal", str(goal), "--joints", "6"]
    assert main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "the arm did not move: frames only" in printed and "sent 1 command " in printed
    assert [p.name for p in (out / "frames").iterdir()] == ["step_0000.png"]
    (record,) = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert record["failure"] == "source_ended" and record["iterations"] == 1


def test_servo_refuses_a_frame_over_the_pixel_limit_in_one_line(camera_folder, tmp_path, capsys):
    from pkm_gym.hardware.sources import write_image

    big = np.zeros((6100, 6000, 3), np.uint8)  # 36.6 megapixels, 110 MB
    (tmp_path / "frames").mkdir()
    write_image(tmp_path / "frames" / "big.png", big)
    del big
    goal, big_file = camera_folder.parent / "goal.png", tmp_path / "frames" / "big.png"
    for camera, goal_image in ((camera_folder, big_file), (tmp_path / "frames", goal)):
        argv = ["servo", "--camera", str(camera), "--goal", str(goal_image), "--joints", "3"]
        with pytest.raises(SystemExit) as exit_info:
            main([*argv, "--out", str(tmp_path / "run"), "--force"])
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and len(err.strip().splitlines()) == 1, err
        assert err.startswith("pkm-gym servo: error: ")
        assert "a 6000x6100 frame is over MAX_FRAME_PIXELS" in err


def test_servo_refuses_frames_of_another_size_than_the_goal(camera_folder, tmp_path, capsys):
    """A camera folder whose frames are not the goal image's size is refused in one line
    before any frame is servoed on."""
    small = tmp_path / "small"
    small.mkdir()
    for path in sorted(camera_folder.glob("*.png"))[:2]:
        frame = cv2.imread(str(path))
        cv2.imwrite(str(small / path.name), cv2.resize(frame, (320, 240)))
    goal = camera_folder.parent / "goal.png"
    argv = ["servo", "--camera", str(small), "--goal", str(goal), "--joints", "3"]
    with pytest.raises(SystemExit) as exit_info:
        main([*argv, "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and len(err.strip().splitlines()) == 1, err
    assert "320x240" in err
    assert not (tmp_path / "run" / "episodes.jsonl").exists()
