"""Figures and tables of the ``vision`` suite (``benchmarks/suite_files/vision.toml``)
from its episode records, through the report's summary rows: success against pixel
noise, against calibration error, with random cameras, and image against model
features. ``python -m pkm_gym.benchmarks.vision_figures RUN_DIR OUT_DIR``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from pkm_gym.benchmarks.records import EPISODES, read_records
from pkm_gym.benchmarks.report import save_figure, summarise, summary_csv, summary_markdown

from pkm_gym.atomic_files import write_text_atomic

SWEEP_CONTROLLERS = ("pkm", "broyden", "ibvs-calibrated")
FIGURES = (
    "success_vs_noise.png",
    "success_vs_calibration.png",
    "random_cameras.png",
    "image_vs_model.png",
)


def _rows(rows: list[dict[str, Any]], prefix: str) -> list[dict[str, Any]]:
    return [row for row in rows if row["suite"].startswith(prefix)]


def _suite(rows: list[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    return [row for row in rows if row["suite"] == name]


#: The image suite with a lost marker ending the episode, beside its default twin.
ENDING = " on_lost=end"


def _image_envs(rows: list[dict[str, Any]]) -> list[str]:
    """The envs (id and joints) with an ``image`` suite and a ``model`` twin."""
    envs = [row["suite"].removeprefix("image ") for row in _rows(rows, "image ")]
    return [env for env in dict.fromkeys(envs) if _suite(rows, f"model {env}")]


def _level(records: list[dict[str, Any]], suite: str, key: str) -> float:
    """The env option ``key`` of ``suite``'s records."""
    return float(next(r for r in records if r["suite"] == suite)["env_kwargs"][key])


def _controllers(rows: list[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(row["controller"] for row in rows))


def _family(spec: str) -> str:
    """The line a controller spec belongs to: the noise suites' ``pkm[alpha=...]``
    (alpha set per level from the noise) make one line."""
    return "pkm[alpha=16 sigma^2]" if spec.startswith("pkm[alpha=") else spec


def _sweep(
    records: list[dict[str, Any]], rows: list[dict[str, Any]], key: str
) -> dict[str, list[tuple[float, float]]]:
    """Controller -> [(level of ``key``, success rate)] over ``rows``, by level."""
    lines: dict[str, list[tuple[float, float]]] = {}
    for row in rows:
        level = _level(records, row["suite"], key)
        lines.setdefault(_family(row["controller"]), []).append((level, row["success_rate"]))
    return {name: sorted(points) for name, points in lines.items()}


def _sweep_axis(axis: plt.Axes, lines, style: str, label: str = "", hollow: bool = False):
    """A line (or markers) of success (%) per controller, colours in controller order."""
    for colour, (name, points) in enumerate(lines.items()):
        x, y = np.array(points).T
        axis.plot(
            x,
            100 * y,
            style,
            color=f"C{colour}",
            label=f"{name}{label}",
            markerfacecolor="none" if hollow else None,
            markersize=9 if hollow else 6,
        )


def plot_noise(records: list[dict[str, Any]], rows: list[dict[str, Any]], path: Path) -> None:
    """Success (%) against pixel noise (px, standard deviation), per controller."""
    figure, axis = plt.subplots(figsize=(6.0, 3.8))
    _sweep_axis(axis, _sweep(records, _rows(rows, "noise "), "pixel_noise"), "o-")
    axis.set_xlabel("pixel noise sigma (px); success: RMS error <= 1 + 2 sigma px")
    axis.set_ylabel("success (%)")
    axis.set_ylim(50, 101)
    axis.set_title("6-joint PUMA 560, fixed camera, model features, 100 tasks", fontsize=9)
    _finish(figure, axis, path)


def plot_calibration(records: list[dict[str, Any]], rows: list[dict[str, Any]], path: Path) -> None:
    """Success (%) against calibration error (mm, deg and % at once): model features as
    lines, image features as open markers."""
    figure, axis = plt.subplots(figsize=(6.0, 3.8))
    for prefix, style, label in (("calibration ", "o-", ""), ("image calibration ", "s", " image")):
        chosen = [r for r in _rows(rows, prefix) if r["controller"] in SWEEP_CONTROLLERS]
        lines = {
            name: [(1000 * x, y) for x, y in points]
            for name, points in _sweep(records, chosen, "camera_error_m").items()
        }
        _sweep_axis(axis, lines, style, label, hollow=style == "s")
    axis.set_xscale("symlog", linthresh=1.0)
    axis.set_xticks([0, 1, 2, 5, 10, 20], ["0", "1", "2", "5", "10", "20"])
    axis.set_xlabel("calibration error: camera position mm, orientation deg, focal length %")
    axis.set_ylabel("success (%)")
    axis.set_ylim(50, 101)
    axis.set_title("6-joint PUMA 560, fixed camera, 100 tasks per level", fontsize=9)
    _finish(figure, axis, path)


def _bars(axis: plt.Axes, groups: list[tuple[str, list[dict[str, Any]]]]) -> None:
    """Grouped bars of success (%): one group per controller, one bar per (label, rows)."""
    names = _controllers([row for _, rows in groups for row in rows])
    width = 0.8 / len(groups)
    for index, (label, rows) in enumerate(groups):
        rate = {row["controller"]: 100 * row["success_rate"] for row in rows}
        x = np.arange(len(names)) + (index - (len(groups) - 1) / 2) * width
        axis.bar(x, [rate.get(name, np.nan) for name in names], width, label=label)
    axis.set_xticks(np.arange(len(names)), names, rotation=20, fontsize=8)
    axis.set_ylabel("success (%)")
    axis.set_ylim(0, 119)


def plot_random_cameras(rows: list[dict[str, Any]], path: Path) -> None:
    """Success (%) per controller with the nominal camera and with random cameras."""
    figure, axis = plt.subplots(figsize=(7.0, 3.8))
    groups = [
        ("nominal camera, model", _suite(rows, "model Puma560EyeToHand 6j")),
        ("random cameras, model", _suite(rows, "random camera model")),
        ("nominal camera, image", _suite(rows, "image Puma560EyeToHand 6j")),
        ("random cameras, image", _suite(rows, "random camera image")),
    ]
    _bars(axis, [(label, chosen) for label, chosen in groups if chosen])
    axis.set_title("6-joint PUMA 560, 100 tasks (random: one camera pose per task)", fontsize=9)
    _finish(figure, axis, path, ncol=4, loc="upper center")


def plot_image_vs_model(rows: list[dict[str, Any]], path: Path) -> None:
    """A panel per env (id and joints): success (%) per controller, image features
    against model features on the same tasks."""
    envs = _image_envs(rows)
    columns = 4
    figure, axes = plt.subplots(
        -(-len(envs) // columns), columns, figsize=(16, 7), squeeze=False, sharey=True
    )
    for axis, env in zip(axes.ravel(), envs, strict=False):
        model = [r for r in _suite(rows, f"model {env}") if r["controller"] != "pkm[law=gradient]"]
        groups = [("model", model), ("image", _suite(rows, f"image {env}"))]
        ending = _suite(rows, f"image {env}{ENDING}")
        _bars(axis, groups + ([("image, on_lost=end", ending)] if ending else []))
        axis.set_title(env, fontsize=9)
    for axis in axes.ravel()[len(envs) :]:
        axis.set_visible(False)
    axes.ravel()[0].legend(fontsize=7)
    figure.tight_layout()
    save_figure(figure, path)


def _percent(rate: float | None) -> str:
    return "-" if rate is None else f"{100 * rate:.0f}"


def _grid_table(lines: dict[str, list[tuple[float, float]]], header: str, unit: str) -> str:
    """Markdown: a row per line (controller), a column per level, success in %."""
    levels = sorted({level for points in lines.values() for level, _ in points})
    out = [f"| {header} | " + " | ".join(f"{level:g} {unit}" for level in levels) + " |"]
    out.append("|---|" + "---|" * len(levels))
    for name, points in lines.items():
        rate = dict(points)
        out.append(f"| {name} | " + " | ".join(_percent(rate.get(lv)) for lv in levels) + " |")
    return "\n".join(out) + "\n"


def tables_markdown(records: list[dict[str, Any]], rows: list[dict[str, Any]]) -> str:
    """The tables behind the figures: success (%) per controller and level or env."""
    parts = []
    if _rows(rows, "noise "):
        lines = _sweep(records, _rows(rows, "noise "), "pixel_noise")
        parts += ["Success (%) against pixel noise sigma:\n", _grid_table(lines, "", "px")]
    for prefix, what in (("calibration ", "model"), ("image calibration ", "image")):
        if _rows(rows, prefix):
            chosen = _sweep(records, _rows(rows, prefix), "camera_error_m")
            lines = {name: [(1000 * x, y) for x, y in pts] for name, pts in chosen.items()}
            parts += [
                f"Success (%) against calibration error, {what} features:\n",
                _grid_table(lines, "", "mm/deg/%"),
            ]
    envs = _image_envs(rows)
    if envs:
        table = [
            "| env | controller | model | image | image - model | image, on_lost=end |",
            "|---|---|---|---|---|---|",
        ]
        for env in envs:
            model = {r["controller"]: r["success_rate"] for r in _suite(rows, f"model {env}")}
            ending = {
                r["controller"]: r["success_rate"] for r in _suite(rows, f"image {env}{ENDING}")
            }
            for row in _suite(rows, f"image {env}"):
                name, image = row["controller"], row["success_rate"]
                base = model.get(name)
                gap = "-" if base is None else f"{100 * (image - base):+.0f}"
                table.append(
                    f"| {env} | {name} | {_percent(base)} | {_percent(image)} | {gap} | "
                    f"{_percent(ending.get(name))} |"
                )
        parts += ["Success (%), model against image features:\n", "\n".join(table) + "\n"]
    cameras = [("random camera model", "model"), ("random camera image", "image")]
    if any(_rows(rows, prefix) for prefix, _ in cameras):
        table = [
            "| features | controller | success | median iters | failures |",
            "|---|---|---|---|---|",
        ]
        for prefix, what in cameras:
            for row in _rows(rows, prefix):
                iterations = row["median_iterations"]
                table.append(
                    f"| {what} | {row['controller']} | {_percent(row['success_rate'])} | "
                    f"{'-' if iterations is None else f'{iterations:g}'} | {row['failures']} |"
                )
        parts += ["Random cameras, 6-joint PUMA 560:\n", "\n".join(table) + "\n"]
    return "\n".join(parts)


def _finish(figure: plt.Figure, axis: plt.Axes, path: Path, **legend: Any) -> None:
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7, **legend)
    figure.tight_layout()
    save_figure(figure, path)


def write_vision_report(records: list[dict[str, Any]], out_dir: Path) -> list[dict[str, Any]]:
    """summary.csv, summary.md, tables.md (``tables_markdown``) and ``FIGURES`` into
    ``out_dir``; returns the rows."""
    rows = summarise(records)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "summary.csv", summary_csv(rows))
    write_text_atomic(out_dir / "summary.md", summary_markdown(rows))
    write_text_atomic(out_dir / "tables.md", tables_markdown(records, rows))
    noise, calibration, cameras, image = FIGURES
    if _rows(rows, "noise "):
        plot_noise(records, rows, out_dir / noise)
    if _rows(rows, "calibration "):
        plot_calibration(records, rows, out_dir / calibration)
    if _rows(rows, "random camera"):
        plot_random_cameras(rows, out_dir / cameras)
    if _rows(rows, "image "):
        plot_image_vs_model(rows, out_dir / image)
    return rows


def main(argv: list[str]) -> None:
    run_dir, out_dir = (Path(arg) for arg in argv)
    write_vision_report(read_records(run_dir / EPISODES), out_dir)


if __name__ == "__main__":
    main(sys.argv[1:])
