"""Trained stable-baselines3 policies shipped with the package, by name: each folder in
``models/`` beside this module, in the safe format (``policy_files``) with its training
record. Names never resolve to files in the working directory."""

from __future__ import annotations

import re
from pathlib import Path

MODELS_DIR = Path(__file__).parent / "models"
#: What a shipped model's name looks like; anything else in ``sb3:`` is a path.
NAME = re.compile(r"[A-Za-z0-9_-]+")


def shipped_models() -> dict[str, Path]:
    """Name -> folder of every shipped policy."""
    if not MODELS_DIR.is_dir():
        return {}
    return {folder.name: folder for folder in sorted(MODELS_DIR.iterdir()) if folder.is_dir()}


def resolve_model(name_or_path: str) -> Path:
    """The shipped model's folder for a bare name (letters, digits, ``_`` and ``-``),
    ValueError naming the shipped ones for an unknown name; anything else as a path."""
    if NAME.fullmatch(name_or_path):
        models = shipped_models()
        if name_or_path in models:
            return models[name_or_path]
        raise ValueError(
            f"no shipped model {name_or_path!r} (shipped: {', '.join(models) or 'none'}); "
            f"a model of your own goes by its path, e.g. ./{name_or_path}"
        )
    if not name_or_path.strip():
        raise ValueError("sb3: needs a shipped model's name or a model's path")
    return Path(name_or_path).expanduser()
