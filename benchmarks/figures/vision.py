"""Figures and tables of the ``vision`` suite (``benchmarks/harness/suite_files/vision.toml``)
from its episode records, through the report's summary rows: success against pixel
noise, against calibration error, with random cameras, and image against model
features, each rate with its Wilson 95 % interval (error bars on the figures).
``python -m pkm_gym.benchmarks.figures.vision RUN_DIR OUT_DIR`` from a run's records;
``... --from-summary RUN_DIR OUT_DIR`` the tables and figures again from the run's
``summary.csv`` and ``suites.toml`` alone (a published folder without its records)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from pkm_gym.files.atomic_files import write_text_atomic

from ..analysis.plotting import save_figure
from ..analysis.summary_file import read_summary_csv
from ..analysis.summary_rows import summarise
from ..analysis.summary_tables import summary_csv, summary_markdown
from ..harness.run_folder import SUITES_FILE
from ..harness.suite_toml import load_suites
from ..records import EPISODES, read_records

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


#: Suite name -> its env options (``levels_of_records``, ``levels_of_suites``).
Levels = dict[str, dict[str, Any]]


def levels_of_records(records: list[dict[str, Any]]) -> Levels:
    """Each suite's env options, from its records."""
    return {record["suite"]: record["env_kwargs"] for record in records}


def levels_of_suites(path: Path) -> Levels:
    """Each suite's env options, from a run's ``suites.toml``."""
    return {suite.name: dict(suite.env_kwargs) for suite in load_suites(path)}


def _controllers(rows: list[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(row["controller"] for row in rows))


def _family(spec: str) -> str:
    """The line a controller spec belongs to: the noise suites' ``pkm[alpha=...]``
    (alpha set per level from the noise) make one line."""
    return "pkm[alpha=16 sigma^2]" if spec.startswith("pkm[alpha=") else spec


#: A controller's line of a sweep: (level, its summary row) by level.
Line = list[tuple[float, dict[str, Any]]]


def _sweep(
    levels: Levels, rows: list[dict[str, Any]], key: str, scale: float = 1.0
) -> dict[str, Line]:
    """Controller -> [(``scale`` x level of the env option ``key``, row)] over ``rows``."""
    lines: dict[str, Line] = {}
    for row in rows:
        level = scale * float(levels[row["suite"]][key])
        lines.setdefault(_family(row["controller"]), []).append((level, row))
    return {name: sorted(points, key=lambda point: point[0]) for name, points in lines.items()}


def _error_bars(rows: list[dict[str, Any]]) -> np.ndarray:
    """The (2, n) distances (%) below and above each row's success to its interval."""
    rate = np.array([row["success_rate"] for row in rows])
    low = np.array([row["success_rate_low"] for row in rows])
    high = np.array([row["success_rate_high"] for row in rows])
    return 100 * np.array([rate - low, high - rate])


def _sweep_axis(
    axis: plt.Axes, lines: dict[str, Line], style: str, label: str = "", hollow: bool = False
) -> None:
    """A line (or markers) of success (%) per controller with its 95 % intervals as error
    bars, colours in controller order."""
    for colour, (name, points) in enumerate(lines.items()):
        x = np.array([level for level, _ in points])
        rows = [row for _, row in points]
        axis.errorbar(
            x,
            [100 * row["success_rate"] for row in rows],
            yerr=_error_bars(rows),
            fmt=style,
            color=f"C{colour}",
            label=f"{name}{label}",
            markerfacecolor="none" if hollow else None,
            markersize=9 if hollow else 6,
            capsize=2,
            elinewidth=0.8,
        )


def plot_noise(levels: Levels, rows: list[dict[str, Any]], path: Path) -> None:
    """Success (%) against pixel noise (px, standard deviation), per controller."""
    figure, axis = plt.subplots(figsize=(6.0, 3.8))
    _sweep_axis(axis, _sweep(levels, _rows(rows, "noise "), "pixel_noise"), "o-")
    axis.set_xlabel("pixel noise sigma (px); success: RMS error <= 1 + 2 sigma px")
    axis.set_ylabel("success (%)")
    axis.set_ylim(40, 101)
    axis.set_title("6-joint PUMA 560, fixed camera, model features, 100 tasks", fontsize=9)
    _finish(figure, axis, path)


def plot_calibration(levels: Levels, rows: list[dict[str, Any]], path: Path) -> None:
    """Success (%) against calibration error (mm, deg and % at once): model features as
    lines, image features as open markers."""
    figure, axis = plt.subplots(figsize=(6.0, 3.8))
    for prefix, style, label in (("calibration ", "o-", ""), ("image calibration ", "s", " image")):
        chosen = [r for r in _rows(rows, prefix) if r["controller"] in SWEEP_CONTROLLERS]
        lines = _sweep(levels, chosen, "camera_error_m", scale=1000.0)
        _sweep_axis(axis, lines, style, label, hollow=style == "s")
    axis.set_xscale("symlog", linthresh=1.0)
    axis.set_xticks([0, 1, 2, 5, 10, 20], ["0", "1", "2", "5", "10", "20"])
    axis.set_xlabel("calibration error: camera position mm, orientation deg, focal length %")
    axis.set_ylabel("success (%)")
    axis.set_ylim(40, 101)
    axis.set_title("6-joint PUMA 560, fixed camera, 100 tasks per level", fontsize=9)
    _finish(figure, axis, path)


def _bars(axis: plt.Axes, groups: list[tuple[str, list[dict[str, Any]]]]) -> None:
    """Grouped bars of success (%) with their 95 % intervals: one group per controller,
    one bar per (label, rows)."""
    names = _controllers([row for _, rows in groups for row in rows])
    width = 0.8 / len(groups)
    for index, (label, rows) in enumerate(groups):
        by_name = {row["controller"]: row for row in rows}
        present = [i for i, name in enumerate(names) if name in by_name]
        chosen = [by_name[names[i]] for i in present]
        x = np.array(present) + (index - (len(groups) - 1) / 2) * width
        axis.bar(x, [100 * row["success_rate"] for row in chosen], width, label=label)
        axis.errorbar(
            x,
            [100 * row["success_rate"] for row in chosen],
            yerr=_error_bars(chosen),
            fmt="none",
            ecolor="0.25",
            elinewidth=0.8,
            capsize=2,
        )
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


def _percent(row: dict[str, Any] | None) -> str:
    """A row's success (%) with its Wilson 95 % interval, "98 [93-99]"; "-" for none."""
    if row is None:
        return "-"
    low, high = row["success_rate_low"], row["success_rate_high"]
    return f"{100 * row['success_rate']:.0f} [{100 * low:.0f}-{100 * high:.0f}]"


def _grid_table(lines: dict[str, Line], header: str, unit: str) -> str:
    """Markdown: a row per line (controller), a column per level, success in % with its
    interval."""
    levels = sorted({level for points in lines.values() for level, _ in points})
    out = [f"| {header} | " + " | ".join(f"{level:g} {unit}" for level in levels) + " |"]
    out.append("|---|" + "---|" * len(levels))
    for name, points in lines.items():
        by_level = dict(points)
        cells = " | ".join(_percent(by_level.get(level)) for level in levels)
        out.append(f"| {name} | {cells} |")
    return "\n".join(out) + "\n"


#: The tables' note on their cells.
CELLS = "Each cell: success (%) on the suite's tasks, with its Wilson 95 % interval [low-high]."


def tables_markdown(levels: Levels, rows: list[dict[str, Any]]) -> str:
    """The tables behind the figures: success (%) per controller and level or env, with
    the intervals."""
    parts = [CELLS + "\n"]
    if _rows(rows, "noise "):
        lines = _sweep(levels, _rows(rows, "noise "), "pixel_noise")
        parts += ["Success (%) against pixel noise sigma:\n", _grid_table(lines, "", "px")]
    for prefix, what in (("calibration ", "model"), ("image calibration ", "image")):
        if _rows(rows, prefix):
            lines = _sweep(levels, _rows(rows, prefix), "camera_error_m", scale=1000.0)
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
            model = {r["controller"]: r for r in _suite(rows, f"model {env}")}
            ending = {r["controller"]: r for r in _suite(rows, f"image {env}{ENDING}")}
            for row in _suite(rows, f"image {env}"):
                base = model.get(row["controller"])
                gap = (
                    "-"
                    if base is None
                    else f"{100 * (row['success_rate'] - base['success_rate']):+.0f}"
                )
                table.append(
                    f"| {env} | {row['controller']} | {_percent(base)} | {_percent(row)} | "
                    f"{gap} | {_percent(ending.get(row['controller']))} |"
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
                    f"| {what} | {row['controller']} | {_percent(row)} | "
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
    ``out_dir`` from a run's records; returns the rows."""
    rows = summarise(records)
    write_vision_tables(levels_of_records(records), rows, out_dir)
    return rows


def write_vision_tables(levels: Levels, rows: list[dict[str, Any]], out_dir: Path) -> None:
    """summary.csv, summary.md, tables.md and ``FIGURES`` into ``out_dir`` from summary
    rows and the suites' env options."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "summary.csv", summary_csv(rows))
    write_text_atomic(out_dir / "summary.md", summary_markdown(rows))
    write_text_atomic(out_dir / "tables.md", tables_markdown(levels, rows))
    noise, calibration, cameras, image = FIGURES
    if _rows(rows, "noise "):
        plot_noise(levels, rows, out_dir / noise)
    if _rows(rows, "calibration "):
        plot_calibration(levels, rows, out_dir / calibration)
    if _rows(rows, "random camera"):
        plot_random_cameras(rows, out_dir / cameras)
    if _rows(rows, "image "):
        plot_image_vs_model(rows, out_dir / image)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path, help="a bench folder of the vision suite")
    parser.add_argument("out_dir", type=Path, help="where the tables and figures go")
    parser.add_argument(
        "--from-summary",
        action="store_true",
        help="read RUN_DIR's summary.csv and suites.toml instead of its episodes.jsonl",
    )
    args = parser.parse_args(argv)
    if args.from_summary:
        rows = read_summary_csv(args.run_dir / "summary.csv")
        write_vision_tables(levels_of_suites(args.run_dir / SUITES_FILE), rows, args.out_dir)
    else:
        write_vision_report(read_records(args.run_dir / EPISODES), args.out_dir)


if __name__ == "__main__":
    main()
