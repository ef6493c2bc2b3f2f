"""The wheel carries the MJCF assets, the RL hyperparameters and the shipped policies,
and an installed (non-editable) copy finds the assets."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_ships_assets_and_installed_copy_loads_them(tmp_path) -> None:
    # From a copy without build/: setuptools would reuse a stale build/lib.
    source = tmp_path / "source"
    shutil.copytree(
        ROOT, source, ignore=shutil.ignore_patterns(".venv", ".git", "build", "site", "*.egg-info")
    )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "build",
            "--wheel",
            "--no-isolation",
            "--outdir",
            str(tmp_path / "dist"),
            str(source),
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    (wheel,) = (tmp_path / "dist").glob("pkm_gym-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for robot in ("puma560", "js10"):
        assert f"pkm_gym/_assets/mjcf/{robot}.xml" in names
    top_level = {name.split("/")[0] for name in names if not name.startswith("pkm_gym-")}
    assert top_level == {"pkm_gym"}, f"the wheel installs more than pkm_gym: {top_level}"
    for package in ("controllers", "benchmarks", "envs"):
        assert f"pkm_gym/{package}/__init__.py" in names
    # Every Python module of the source folders is in the wheel (a subpackage missing
    # from pyproject's package list installs nothing of itself with pip install .).
    root = Path(__file__).resolve().parents[1]
    folders = {
        "pkm_gym": "pkm_gym",
        "controllers": "pkm_gym/controllers",
        "benchmarks": "pkm_gym/benchmarks",
    }
    for folder, installed in folders.items():
        for path in (root / folder).rglob("*.py"):
            relative = path.relative_to(root / folder).as_posix()
            if folder == "pkm_gym" and relative.split("/")[0] in ("controllers", "benchmarks"):
                continue  # links to the mapped folders in a worktree
            assert f"{installed}/{relative}" in names, f"{installed}/{relative} is not shipped"
    assert "pkm_gym/controllers/learning/rl_hyperparams.toml" in names
    for algo in ("sac", "ppo"):  # RL Zoo's hyperparameters (pkm_gym.rl_zoo)
        assert f"pkm_gym/rl_zoo/{algo}.yml" in names
    assert "pkm_gym/py.typed" in names
    for model in ("3j_sac", "3j_ppo", "6j_sac"):
        folder = f"pkm_gym/controllers/models/sb3/puma560_eye_to_hand_{model}"
        for name in ("policy.json", "policy.safetensors", "vecnormalize.json", "training.json"):
            assert f"{folder}/{name}" in names

    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    probe = (
        "import sys; sys.path.insert(0, sys.argv[1]); import pkm_gym.assets as a; "
        "from pkm_gym.controllers.models.shipped_models import shipped_models; "
        "m = a.load_model('js10'); print(a.mjcf_dir()); print(m.nq); "
        "print(len(shipped_models()))"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe, str(target)],
        cwd=tmp_path,
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    folder, nq, n_models = result.stdout.split()
    assert Path(folder) == target / "pkm_gym" / "_assets" / "mjcf"
    assert nq == "6"
    models = ROOT / "controllers" / "models" / "sb3"
    shipped = {path.parent.name for path in models.glob("*/policy.json")}
    assert int(n_models) == len(shipped) >= 3
