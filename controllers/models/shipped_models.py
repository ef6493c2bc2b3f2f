"""Trained models shipped with the package, by name: stable-baselines3 policies in
``sb3/`` beside this module, in the safe format (``policy_files``), and learned
Jacobians in ``jacobian/`` (``jacobian_net``), each folder with its training
record. Names never resolve to files in the working directory."""

from __future__ import annotations

import re
from pathlib import Path

MODELS_DIR = Path(__file__).parent / "sb3"
JACOBIAN_MODELS_DIR = Path(__file__).parent / "jacobian"
#: Where each kind of shipped model lives: ``sb3:NAME`` and ``jacobian-net:NAME``.
MODEL_DIRS = {"sb3": MODELS_DIR, "jacobian": JACOBIAN_MODELS_DIR}
#: What a shipped model's name looks like; anything else after the prefix is a path.
NAME = re.compile(r"[A-Za-z0-9_-]+")


def shipped_models(kind: str = "sb3") -> dict[str, Path]:
    """Name -> folder of every shipped model of ``kind`` (``MODEL_DIRS``)."""
    folder = MODEL_DIRS[kind]
    if not folder.is_dir():
        return {}
    return {model.name: model for model in sorted(folder.iterdir()) if model.is_dir()}


def resolve_model(name_or_path: str, kind: str = "sb3") -> Path:
    """The shipped model's folder for a bare name (letters, digits, ``_`` and ``-``),
    ValueError naming the shipped ones of ``kind`` for an unknown name; anything else as
    a path."""
    if NAME.fullmatch(name_or_path):
        models = shipped_models(kind)
        if name_or_path in models:
            return models[name_or_path]
        raise ValueError(
            f"no shipped model {name_or_path!r} (shipped: {', '.join(models) or 'none'}); "
            f"a model of your own goes by its path, e.g. ./{name_or_path}"
        )
    if not name_or_path.strip():
        raise ValueError(f"{kind}: needs a shipped model's name or a model's path")
    return Path(name_or_path).expanduser()
