"""The files of an SB3 or sbx run (``training``): the policy in the safe format and the
framework's own ``model.zip`` (with its VecNormalize pickle), the learning curve
(``learning_curve.csv`` and ``.png``) and ``training.json``; and ``TrainResult``, where
they are."""

from __future__ import annotations

import io
import json
import pickle
import signal
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from pkm_gym.files.atomic_files import write_bytes_atomic

from ..models.policy_files import save_policy
from .hyperparameters import SBX_ALGORITHMS, run_hyperparameters
from .learning_curves import curve_csv
from .run_info import versions
from .sb3_callbacks import Checkpointer

CURVE_COLUMNS = ("timesteps", "episode_reward", "episode_length", "is_success")
ROLLING_EPISODES = 20  # episodes in the rolling means of the learning-curve plot
VECNORMALIZE_SUFFIX = "_vecnormalize.pkl"


@dataclass(frozen=True)
class TrainResult:
    """Where ``train`` wrote its files, and the run's figures."""

    #: The folder: ``sb3:FOLDER`` loads its safe files.
    folder: Path
    model: Path
    vecnormalize: Path | None
    learning_curve_csv: Path
    learning_curve_png: Path
    metadata: Path
    steps_done: int
    wall_s: float
    episodes: int
    #: Fraction of the last ``ROLLING_EPISODES`` finished episodes that succeeded.
    final_success_rate: float
    #: The signal (SIGINT, SIGTERM) that stopped the run at a checkpoint, if one did.
    stopped_by: int | None = None


def _curve_csv(rows: list[tuple[int, float, int, bool]]) -> bytes:
    """``learning_curve.csv`` of the episode rows (returns to 6 significant digits)."""
    formatted = ((steps, f"{ret:.6g}", length, int(ok)) for steps, ret, length, ok in rows)
    return curve_csv(CURVE_COLUMNS, formatted)


def _rolling_mean(values: np.ndarray) -> np.ndarray:
    """Mean of each value and up to ``ROLLING_EPISODES - 1`` before it."""
    sums = np.cumsum(np.insert(values.astype(float), 0, 0.0))
    ends = np.arange(1, len(values) + 1)
    starts = np.maximum(ends - ROLLING_EPISODES, 0)
    return (sums[ends] - sums[starts]) / (ends - starts)


#: What an episode's return sums, per reward kind of the env (pkm_gym/envs/reward.py).
RETURN_LABELS = {
    "dense": "sum of -RMS px / half diagonal px",
    "sparse": "steps outside the success radius, negated",
    "log": "sum of -log(1 + RMS px) / log 101",
}


def _curve_png(rows: list[tuple[int, float, int, bool]], title: str, reward: str) -> bytes:
    """Episode return (of the env's ``reward`` kind) and success rate (rolling means)
    against env steps, as PNG bytes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8.0, 5.5), dpi=100, layout="constrained")
    FigureCanvasAgg(figure)
    returns_axes, success_axes = figure.subplots(2, 1, sharex=True)
    table = np.array([row[:2] + (row[3],) for row in rows], dtype=float).reshape(-1, 3)
    steps, returns, successes = table.T
    label = f"rolling mean, {ROLLING_EPISODES} episodes"
    returns_axes.plot(steps, returns, ".", color="0.7", markersize=3, label="episode")
    returns_axes.plot(steps, _rolling_mean(returns), color="C0", label=label)
    returns_axes.set_ylabel(f"episode return\n({RETURN_LABELS[reward]})")
    returns_axes.legend(loc="lower right", fontsize="small")
    success_axes.plot(steps, _rolling_mean(successes), color="C2")
    success_axes.set_ylim(-0.05, 1.05)
    success_axes.set_ylabel(f"success rate\n({label})")
    success_axes.set_xlabel("env steps (timesteps)")
    if not rows:
        returns_axes.text(
            0.5, 0.5, "no finished episode", ha="center", transform=returns_axes.transAxes
        )
    figure.suptitle(textwrap.fill(title, 100), fontsize="medium")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def write_outputs(
    run: dict[str, Any],
    out_dir: Path,
    model: BaseAlgorithm,
    venv: VecEnv,
    rows: list[tuple[int, float, int, bool]],
    sessions: list[dict[str, Any]],
    saver: Checkpointer,
    stopped_by: int | None,
    command: str | None,
    machine: dict[str, Any],
) -> TrainResult:
    """The policy (safe format and SB3's zip), the learning curve and training.json."""
    algo, env_id, env_kwargs = run["algo"], run["env_id"], run["env_kwargs"]
    model_path = out_dir / "model.zip"
    buffer = io.BytesIO()
    model.save(buffer)
    write_bytes_atomic(model_path, buffer.getvalue())
    vecnormalize_path = None
    normalizer = venv if isinstance(venv, VecNormalize) else None
    if normalizer is not None:
        vecnormalize_path = out_dir / f"{model_path.stem}{VECNORMALIZE_SUFFIX}"
        write_bytes_atomic(vecnormalize_path, pickle.dumps(normalizer))
    if algo in SBX_ALGORITHMS:
        from .sbx_training import export_policy, sbx_record

        export_policy(model, normalizer, out_dir)
    else:
        save_policy(model, normalizer, out_dir)
    csv_path, png_path = out_dir / "learning_curve.csv", out_dir / "learning_curve.png"
    write_bytes_atomic(csv_path, _curve_csv(rows))
    title = f"{algo.upper()} on {env_id} {env_kwargs}"
    write_bytes_atomic(png_path, _curve_png(rows, title, env_kwargs.get("reward", "dense")))
    successes = np.array([row[3] for row in rows[-ROLLING_EPISODES:]], dtype=float)
    final_success_rate = float(successes.mean()) if len(successes) else 0.0
    wall_s = sum(session["wall_s"] for session in sessions)
    steps_done = int(model.num_timesteps)
    record = {
        "algo": algo,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "seed": run["seed"],
        "num_envs": run["num_envs"],
        "steps_requested": run["steps"],
        "steps_done": steps_done,
        "max_wall_s": saver.max_wall_s,
        "stopped_by_wall_clock": saver.reached_wall_clock,
        "stopped_by_signal": None if stopped_by is None else signal.Signals(stopped_by).name,
        "wall_s": round(wall_s, 2),
        "sessions": sessions,
        "episodes": len(rows),
        "final_success_rate": final_success_rate,
        "command": command,
        "hyperparameters": run["hyperparameters"],
        "versions": versions(),
        "machine": machine,
    }
    if algo in SBX_ALGORITHMS:
        record = sbx_record(record, model, run_hyperparameters(run))
    metadata_path = out_dir / "training.json"
    write_bytes_atomic(metadata_path, (json.dumps(record, indent=2) + "\n").encode())
    return TrainResult(
        folder=out_dir,
        model=model_path,
        vecnormalize=vecnormalize_path,
        learning_curve_csv=csv_path,
        learning_curve_png=png_path,
        metadata=metadata_path,
        steps_done=steps_done,
        wall_s=wall_s,
        episodes=len(rows),
        final_success_rate=final_success_rate,
        stopped_by=stopped_by,
    )
