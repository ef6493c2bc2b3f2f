"""Trained stable-baselines3 policies shipped with the package, by name
(``models/<name>/model.zip`` beside this module, with its training record)."""

from __future__ import annotations

from pathlib import Path

MODELS_DIR = Path(__file__).parent / "models"


def shipped_models() -> dict[str, Path]:
    """Name -> model.zip of every shipped policy."""
    if not MODELS_DIR.is_dir():
        return {}
    return {p.parent.name: p for p in sorted(MODELS_DIR.glob("*/model.zip"))}


def resolve_model(path_or_name: str) -> Path:
    """An existing file path as given, else the shipped model of that name; ValueError
    naming the shipped ones otherwise."""
    path = Path(path_or_name).expanduser()
    if path.is_file():
        return path
    models = shipped_models()
    if path_or_name in models:
        return models[path_or_name]
    raise ValueError(
        f"no model file {path_or_name!r} and no shipped model of that name; "
        f"shipped: {', '.join(models) or 'none'}"
    )
