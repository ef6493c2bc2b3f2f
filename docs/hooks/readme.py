"""MkDocs hooks: the repository's README.md as the site's home page and CHANGELOG.md as
its changelog (the README's links into docs/ made relative to the site), and the
installed layout of ``pkm_gym`` for the API pages."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]
PAGES = {"index.md": "README.md", "changelog.md": "CHANGELOG.md"}
#: Where the API pages read ``pkm_gym`` from (mkdocs.yml, ``paths``): the package as
#: installed, with controllers/ and benchmarks/ at pkm_gym.controllers and
#: pkm_gym.benchmarks, copied from the repository's Python files at each build.
API_SOURCE = ROOT / "build" / "api-source"
MAPPED = {"controllers": "controllers", "benchmarks": "benchmarks"}


@event_priority(100)  # before mkdocstrings reads its paths, which must exist then
def on_config(config):
    package = API_SOURCE / "pkm_gym"
    shutil.rmtree(API_SOURCE, ignore_errors=True)
    sources = shutil.ignore_patterns("__pycache__", "models", "*.toml", "*.xml")
    shutil.copytree(ROOT / "pkm_gym", package, ignore=sources)
    for name, folder in MAPPED.items():
        shutil.copytree(ROOT / folder, package / name, ignore=sources)
    return config


def on_files(files, config):
    for name, source in PAGES.items():
        files.append(File.generated(config, name, content=_page(ROOT / source)))
    return files


def _page(path: Path) -> str:
    text = path.read_text(encoding="utf-8")
    return re.sub(r"\]\(docs/", "](", text)  # README links into docs/
