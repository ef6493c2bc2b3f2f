"""The RL learning curves against env steps: for every reinforcement-learning run of a
cell (env and joint count), the share of its training episodes that ended within the
env's success px (1 px) at their last step, binned by env steps; beside them, each
learned family's held-out result at its budget and ``pkm``'s held-out line.

The training episodes are the run's own (``learning_curve.csv``: one row per finished
episode, ``is_success`` read at its last step). They run without termination on
success, so ``is_success`` is holding the goal, on fresh tasks of the env's own
distribution, but with the policy's stochastic actions (SAC samples its Gaussian, PPO
too): a lower bound of the deterministic policy's rate. The held-out markers are the
deterministic policies on the held-out suite (``docs/learned/heldout/summary.csv``).
``python -m pkm_gym.benchmarks.learning.rl_curves`` redraws
``docs/learned/rl_curves.png``.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pkm_gym.controllers.models.shipped_models import JACOBIAN_MODELS_DIR, MODELS_DIR

from ..analysis.seed_groups import SEEDED
from ..analysis.summary_file import read_summary_csv

#: Trainers whose runs bring a per-episode learning curve (``sb3_outputs.CURVE_COLUMNS``).
RL_ALGORITHMS = ("ppo", "sac", "sbx-sac", "sbx-tqc", "sbx-crossq")
BIN_STEPS = 100_000  # env steps per point of a curve
MIN_STEPS = 1_000_000  # runs shorter than this are studies, not budget runs


@dataclass(frozen=True)
class Cell:
    """One panel: an env id and joint count, and the held-out suite that scores it."""

    env_id: str
    n_joints: int

    @property
    def suite(self) -> str:
        """The held-out suite's name (``heldout.toml``), e.g. 'Puma560EyeToHand 6j held-out'."""
        return f"{self.env_id.split('/')[-1].removesuffix('-v0')} {self.n_joints}j held-out"


def episode_rates(curve: Path, bin_steps: int = BIN_STEPS) -> tuple[np.ndarray, np.ndarray]:
    """(bin ends in env steps, share of the episodes finished in each bin that ended in
    success) from a ``learning_curve.csv``; bins without an episode are left out."""
    with curve.open() as file:
        rows = list(csv.DictReader(file))
    if not rows:
        raise ValueError(f"{curve}: no episodes")
    steps = np.array([int(row["timesteps"]) for row in rows])
    success = np.array([int(row["is_success"]) for row in rows], dtype=float)
    index = (steps - 1) // bin_steps
    counts = np.bincount(index)
    kept = np.flatnonzero(counts)
    rates = np.bincount(index, weights=success)[kept] / counts[kept]
    return (kept + 1) * bin_steps, rates


def family(name: str) -> str:
    """A model's family: its name less the ``_sN`` seed suffix (``seed_groups.SEEDED``)."""
    match = SEEDED.match(name)
    return match["family"] if match else name


def rl_runs(models: Path, cell: Cell) -> dict[str, list[Path]]:
    """The budget RL runs (at least ``MIN_STEPS``) of ``cell`` among the model folders
    under ``models``, by family (``sb3:NAME``, as the held-out summary names it)."""
    runs: dict[str, list[Path]] = {}
    for folder in sorted(models.iterdir()):
        path = folder / "training.json"
        if not path.is_file():
            continue
        record = json.loads(path.read_text())
        if record.get("algo") not in RL_ALGORITHMS or record["steps_done"] < MIN_STEPS:
            continue
        if record["env_id"] != cell.env_id or record["env_kwargs"]["n_joints"] != cell.n_joints:
            continue
        runs.setdefault(f"sb3:{family(folder.name)}", []).append(folder)
    return runs


def heldout_points(summary: Path, suite: str, column: str) -> dict[str, list[float]]:
    """The held-out rates in ``column`` of every controller of ``suite``, by family
    (``sb3:NAME`` and ``jacobian-net:NAME`` less their seed suffix, seeds together)."""
    points: dict[str, list[float]] = {}
    for row in read_summary_csv(summary):
        if row["suite"] == suite:
            points.setdefault(family(row["controller"]), []).append(row[column])
    return points


def _budget(models: Path, controller_family: str) -> int | None:
    """The env steps of a family's first model folder under ``models``, from its
    ``training.json``."""
    family_name = controller_family.split(":", 1)[-1]
    for folder in sorted(models.glob(f"{family_name}*")):
        path = folder / "training.json"
        if path.is_file() and family(folder.name) == family_name:
            record = json.loads(path.read_text())
            return int(record.get("steps_done", record.get("env_steps", 0)))
    return None


def _short(controller_family: str, cell: Cell) -> str:
    """A family's name less its cell's model prefix ('sb3:puma560_eye_to_hand_6j_sac_2m'
    -> 'sac_2m'; a learned Jacobian -> 'jacobian-net')."""
    kind, _, name = controller_family.partition(":")
    view = "eye_to_hand" if "EyeToHand" in cell.env_id else "eye_in_hand"
    short = name.removeprefix(f"puma560_{view}_{cell.n_joints}j").removeprefix("_")
    return short or kind


def plot_rl_curves(cells: list[Cell], models: list[Path], summary: Path, path: Path) -> None:
    """One panel per cell: the RL runs' training-episode curves (a thin line per seed, a
    thick one for their mean), each learned family's held-out rate within 1 px at its
    budget (mean of its seeds, their range as a bar) in the same colour, and ``pkm``'s
    held-out line."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    palette = colormaps["tab10"]
    figure = Figure(figsize=(5.2 * len(cells), 4.6), dpi=100, layout="constrained")
    FigureCanvasAgg(figure)
    axes = np.atleast_1d(figure.subplots(1, len(cells), sharey=True))
    for axis, cell in zip(axes, cells, strict=True):
        runs = {name: folders for root in models for name, folders in rl_runs(root, cell).items()}
        points = heldout_points(summary, cell.suite, "final_at_1px")
        learned = {name for name in points if name not in ("pkm", "ibvs-exact")}
        for colour, name in enumerate(sorted(set(runs) | learned)):
            style = {"color": palette(colour % 10)}
            folders = runs.get(name, [])
            curves = [episode_rates(folder / "learning_curve.csv") for folder in folders]
            for steps, rates in curves:
                axis.plot(steps, rates, lw=0.7, alpha=0.45, **style)
            if curves:
                common = min(len(steps) for steps, _ in curves)
                mean = np.mean([rates[:common] for _, rates in curves], axis=0)
                seeds = f"{len(folders)} seed{'s' * (len(folders) > 1)}"
                label = f"{_short(name, cell)} training ({seeds})"
                axis.plot(curves[0][0][:common], mean, lw=2, label=label, **style)
            budget = next((b for root in models if (b := _budget(root, name))), None)
            if name not in learned or budget is None:
                continue
            rates = np.array(points[name])
            mean_rate = rates.mean()
            axis.errorbar(
                [budget],
                [mean_rate],
                yerr=[[mean_rate - rates.min()], [rates.max() - mean_rate]],
                fmt="D",
                ms=6,
                capsize=3,
                label=f"{_short(name, cell)} held out ({len(rates)})",
                **style,
            )
        if "pkm" in points:
            axis.axhline(points["pkm"][0], color="k", ls="--", label="pkm (no training), held out")
        axis.set_ylim(-0.02, 1.02)
        axis.set_xlabel("env steps of training")
        axis.xaxis.set_major_formatter(FuncFormatter(lambda steps, _: f"{steps / 1e6:g}M"))
        axis.set_title(cell.suite.removesuffix(" held-out"), fontsize=9)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    axes[0].set_ylabel("final-step RMS error <= 1 px (holding, 200 steps)")
    figure.suptitle(
        "lines: the RL runs' own training episodes (stochastic actions, fresh tasks), per "
        f"{BIN_STEPS:,} env steps\ndiamonds: deterministic policies on the 100 held-out "
        "tasks at their budget (mean of seeds, range as bar); 2-core x86_64 CPU",
        fontsize=8,
    )
    figure.savefig(path)


CELLS = [
    Cell("pkm_gym/Puma560EyeToHand-v0", 3),
    Cell("pkm_gym/Puma560EyeToHand-v0", 6),
    Cell("pkm_gym/Puma560EyeInHand-v0", 6),
]


def main() -> None:
    """Redraw ``docs/learned/rl_curves.png`` from the shipped models and the RL runs
    kept as records only (``docs/learned/rl/runs``: not shipped, none solved)."""
    docs = Path(__file__).resolve().parents[2] / "docs"
    docs = docs if docs.is_dir() else Path("docs")
    roots = [MODELS_DIR, JACOBIAN_MODELS_DIR, docs / "learned" / "rl" / "runs"]
    summary = docs / "learned" / "heldout" / "summary.csv"
    path = docs / "learned" / "rl_curves.png"
    plot_rl_curves(CELLS, [root for root in roots if root.is_dir()], summary, path)


if __name__ == "__main__":
    main()
