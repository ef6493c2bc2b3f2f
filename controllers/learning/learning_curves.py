"""The "learning vs PKM" figure: final-step success at 5 and 1 px against env steps for
every learned run of one env, with a controller's success from a bench summary as a
horizontal line (it trains on nothing; its exploration is part of each episode).

Runs are folders holding ``training.json``: imitation runs (``controllers.imitation``)
bring their curve (``learning_curve.csv``, scored after each iteration on that module's
fixed tasks); SB3 runs are a point at their budget, scored by ``pkm-gym bench`` on the
suite's seeded tasks (a ``summary.csv`` per run). ``python -m
pkm_gym.controllers.learning.learning_curves`` redraws ``docs/learned/learning_vs_pkm.png``
and ``learning_vs_pkm_6j.png``.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np

IMITATION = ("dagger", "bc")
THRESHOLDS = ((5, "final_at_5px"), (1, "final_at_1px"))


def curve_csv(columns: tuple[str, ...], rows: Iterable[tuple]) -> bytes:
    """A ``learning_curve.csv``: the ``columns`` header, then one line per row."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(rows)
    return text.getvalue().encode()


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as file:
        return list(csv.DictReader(file))


def bench_row(summary: Path, suite: str | None, controller: str) -> dict[str, str]:
    """The row of ``controller`` (and ``suite``, when given) in a bench ``summary.csv``."""
    for row in _rows(summary):
        if row["controller"] == controller and suite in (None, row["suite"]):
            return row
    raise ValueError(f"no row for {controller!r} on {suite!r} in {summary}")


def plot_learning_vs_controller(
    runs: dict[str, Path],
    evals: dict[str, Path],
    reference: dict[str, str],
    reference_name: str,
    path: Path,
    title: str,
) -> None:
    """Two panels (final error <= 5 px, <= 1 px) against env steps (log): a curve per
    imitation run, a point per SB3 run in ``evals`` (its bench ``summary.csv``), and
    ``reference`` (a bench row) as a horizontal line; an SB3 run is scored by the first
    row of its ``evals`` summary."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    palette = colormaps["tab20"]
    figure = Figure(figsize=(12.0, 4.2), dpi=100, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, 2, sharey=True)
    for axis, (threshold, column) in zip(axes, THRESHOLDS, strict=True):
        for colour, (label, folder) in enumerate(sorted(runs.items())):
            record = json.loads((folder / "training.json").read_text())
            style = {"color": palette(colour % 20), "label": label}
            if record["algo"] in IMITATION:
                curve = _rows(folder / "learning_curve.csv")
                steps = np.array([float(row["env_steps"]) for row in curve])
                rate = np.array([float(row[column]) for row in curve])
                axis.plot(steps, rate, "o-", ms=3, **style)
            elif label in evals:
                rate = float(_rows(evals[label])[0][column])
                axis.plot([record["steps_done"]], [rate], "s", ms=7, **style)
        axis.axhline(float(reference[column]), color="k", ls="--", label=reference_name)
        axis.set_xscale("log")
        axis.set_ylim(-0.02, 1.02)
        axis.set_xlabel("env steps of training")
        axis.set_title(f"final-step RMS error <= {threshold} px", fontsize=9)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("fraction of tasks")
    handles, labels = axes[1].get_legend_handles_labels()
    figure.legend(handles, labels, fontsize=7, loc="outside right upper")
    figure.suptitle(title, fontsize=9)
    figure.savefig(path)


#: The figures ``main`` draws: (joints of the PUMA eye-to-hand task, file under
#: ``docs/learned``).
FIGURES = ((3, "learning_vs_pkm.png"), (6, "learning_vs_pkm_6j.png"))


def main() -> None:
    """Redraw ``docs/learned/learning_vs_pkm.png`` (3 joints) and
    ``learning_vs_pkm_6j.png`` from the files under ``docs/``."""
    docs = Path(__file__).resolve().parents[2] / "docs"
    if not docs.is_dir():
        docs = Path("docs")
    learned = docs / "learned"
    runs = {folder.name: folder for folder in sorted((learned / "runs").iterdir())}
    evals = {path.stem: path for path in sorted((learned / "evals").glob("*.csv"))}
    records = {name: json.loads((f / "training.json").read_text()) for name, f in runs.items()}
    for n_joints, file_name in FIGURES:
        suite = f"Puma560EyeToHand {n_joints}j"
        pkm = bench_row(docs / "benchmark" / "summary.csv", suite, "pkm")
        cell = {
            name: runs[name]
            for name, record in records.items()
            if record["env_kwargs"]["n_joints"] == n_joints and "EyeToHand" in record["env_id"]
        }
        plot_learning_vs_controller(
            cell,
            evals,
            pkm,
            "pkm (no training)",
            learned / file_name,
            f"Puma560EyeToHand, {n_joints} joints, start within 1 rad\ncurves: 100 fixed "
            "tasks (imitation), points on the bench's 100 seeded tasks (SB3); 2-core x86_64 CPU",
        )


if __name__ == "__main__":
    main()
