"""``pkm-gym render-model`` as a user runs it, and its errors."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import cv2
import pytest

from pkm_gym.cli import main


@pytest.mark.parametrize("robot", ["puma560", "js10"])
@pytest.mark.parametrize("camera", ["eye_to_hand", "eye_in_hand", "fixed_cam"])
def test_render_model_writes_png_with_markers(tmp_path, capsys, robot, camera) -> None:
    out = tmp_path / "view.png"
    assert (
        main(
            [
                "render-model",
                "--robot",
                robot,
                "--camera",
                camera,
                "--out",
                str(out),
                "--size",
                "320",
                "240",
            ]
        )
        == 0
    )
    image = cv2.imread(str(out))
    assert image.shape == (240, 320, 3)
    assert image.std() > 10  # a scene, not a blank frame
    printed = capsys.readouterr().out
    assert "not detected" not in printed
    errors = [float(v.split()[0]) for v in printed.split(": ")[2:]]
    assert len(errors) == 4 and max(errors) < 1.0
    assert [p.name for p in tmp_path.iterdir()] == ["view.png"]  # no partial file left


def test_render_model_rejects_bad_arguments(tmp_path) -> None:
    for argv in (
        ["render-model", "--robot", "ur5", "--out", str(tmp_path / "a.png")],
        ["render-model", "--out", str(tmp_path / "a.jpg")],
        ["render-model", "--q", "0,0,0", "--out", str(tmp_path / "a.png")],
        ["render-model", "--q", "0,0,x,0,0,0", "--out", str(tmp_path / "a.png")],
        ["render-model", "--q", "0,90,0,0,0,0", "--out", str(tmp_path / "a.png")],
    ):
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
    assert not list(tmp_path.iterdir())


def test_console_script_runs_headless(tmp_path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    out = tmp_path / "p.png"
    result = subprocess.run(
        [sys.executable, "-m", "pkm_gym.cli", "render-model", "--out", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert cv2.imread(str(out)).shape == (480, 640, 3)


def test_gl_default_respects_the_user() -> None:
    code = "import os, pkm_gym; print(os.environ.get('MUJOCO_GL'))"
    base = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    chosen = subprocess.run(
        [sys.executable, "-c", code], env=base, capture_output=True, text=True, check=True
    ).stdout.strip()
    kept = subprocess.run(
        [sys.executable, "-c", code],
        env={**base, "MUJOCO_GL": "osmesa"},
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert (chosen, kept) == ("egl", "osmesa")


@pytest.mark.slow
def test_figures_command_writes_the_checked_figures(tmp_path, capsys) -> None:
    out = tmp_path / "figures"
    assert main(["figures", "--quick", "--out", str(out)]) == 0
    markdown = (out / "figures.md").read_text()
    pictures = sorted(p.name for p in out.glob("*.png"))
    assert pictures and all(name in markdown for name in pictures)
    printed = capsys.readouterr().out
    assert "checks hold" in printed and printed.count("Figure") >= 8


def _help(*command: str) -> str:
    from pkm_gym.cli import build_parser

    parser = build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return (action.choices[command[0]] if command else parser).format_help()
    raise AssertionError("no subcommands")


def test_help_shows_defaults_and_no_markup() -> None:
    from pkm_gym.cli import build_parser

    names = [
        name
        for action in build_parser()._actions
        if isinstance(action, argparse._SubParsersAction)
        for name in action.choices
    ]
    texts = {name: _help(name) for name in names}
    texts["pkm-gym"] = _help()
    for name, text in texts.items():
        assert "``" not in text, name
        assert "default: None" not in text and "default: False" not in text, name
    flat = {name: " ".join(text.split()) for name, text in texts.items()}
    assert "(default: pkm-gym-demo)" in flat["demo"]
    assert "(default: 1)" in flat["demo"]
    assert "(default: puma560)" in flat["render-model"]
    assert "(default: 640 480)" in flat["render-model"]
    assert "(default: perf.json)" in flat["perf"]
    assert "(default: 0)" in flat["train"]


def test_every_option_has_help() -> None:
    from pkm_gym.cli import build_parser

    for action in build_parser()._actions:
        if not isinstance(action, argparse._SubParsersAction):
            continue
        for name, command in action.choices.items():
            for option in command._actions:
                assert option.help, (name, option.option_strings)


def test_video_help_says_the_shortest_video() -> None:
    from pkm_gym.files.video import MIN_SECONDS

    for command in ("demo", "video"):
        text = " ".join(_help(command).split())
        assert f"lasts at least {MIN_SECONDS:g} s" in text, command


def test_bench_records_the_workers_given(tmp_path) -> None:
    import json

    out = tmp_path / "run"
    argv = ["bench", "--env", "pkm_gym/Puma560EyeToHand-v0", "--env-kwargs", '{"n_joints": 3}']
    argv += ["--seeds", "0-1", "--controllers", "pkm", "--workers", "2", "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["sessions"][-1]["workers"] == 2
