"""What ``pip install .`` ships, read from pyproject.toml without a build (the wheel itself
is built in ``tests/test_packaging.py``): every folder with an
``__init__.py`` under the three mapped folders is a listed package, and every data file
the code reads (suite files, the hyperparameter table, the shipped models' files) is
matched by a package-data glob of its package."""

from __future__ import annotations

import fnmatch
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
SETUPTOOLS = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
FOLDERS = SETUPTOOLS["package-dir"]


def _folder(package: str) -> Path:
    """The repository folder of ``package`` under the package-dir mapping."""
    parts = package.split(".")
    for size in range(len(parts), 0, -1):
        mapped = ".".join(parts[:size])
        if mapped in FOLDERS:
            return ROOT / FOLDERS[mapped] / Path(*parts[size:])
    return ROOT / Path(*parts)


def _glob_match(relative: str, glob: str) -> bool:
    """Whether ``relative`` matches ``glob`` part by part (``*`` stops at ``/``, as in
    setuptools' package-data globs)."""
    parts, globs = relative.split("/"), glob.split("/")
    return len(parts) == len(globs) and all(map(fnmatch.fnmatch, parts, globs))


def test_every_python_folder_is_a_listed_package() -> None:
    listed = {_folder(package).resolve() for package in SETUPTOOLS["packages"]}
    found = {
        init.parent.resolve()
        for top in ("pkm_gym", "controllers", "benchmarks", "assets")
        for init in (ROOT / top).rglob("__init__.py")
    }
    assert found - listed == set(), sorted(str(path) for path in found - listed)
    assert all(path.is_dir() for path in listed)


def test_the_data_files_the_code_reads_are_package_data() -> None:
    data = SETUPTOOLS["package-data"]
    wanted = [
        *(ROOT / "benchmarks").rglob("*.toml"),
        *(ROOT / "controllers").rglob("*.toml"),
        *(path for path in (ROOT / "controllers" / "models").rglob("*") if path.is_file()),
    ]
    wanted = [path for path in wanted if path.suffix != ".py" and "__pycache__" not in path.parts]
    assert len(wanted) > 20  # the suite files, the table and every shipped model's files
    missing = []
    for path in wanted:
        owners = [p for p in data if path.is_relative_to(_folder(p))]
        package = max(owners, key=lambda p: len(_folder(p).parts), default=None)
        relative = path.relative_to(_folder(package)).as_posix() if package else ""
        if package is None or not any(_glob_match(relative, glob) for glob in data[package]):
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, missing
