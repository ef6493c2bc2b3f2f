"""``pkm-gym render-model`` as a user runs it, and its errors."""

from __future__ import annotations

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
