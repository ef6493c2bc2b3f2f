"""The files of a learned-Jacobian run (``jacobian_training``): the model
(``JacobianNet.save``), the learning curve (``learning_curve.csv`` and ``.png``: the RMS
pixel residual of the moves and the error against the exact Jacobians, per epoch) and
``training.json``."""

from __future__ import annotations

import io
import json
import platform
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from pkm_gym.files.atomic_files import write_bytes_atomic, write_text_atomic

from ...jacobian_net import TRAINING_FILE, JacobianNet
from ..learning_curves import curve_csv
from ..state.boundary_session import BoundarySession
from .fit import JacobianConfig

CURVE_COLUMNS = ("epoch", "seconds", "train_rms_px", "check_rel_median", "check_rel_p90")


def versions() -> dict[str, str]:
    """The versions a Jacobian run records: Python and the packages it uses (no SB3)."""
    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
    }


def write_outputs(
    run: dict[str, Any],
    config: JacobianConfig,
    out_dir: Path,
    net: JacobianNet,
    rows: list[tuple],
    seeds: list[int],
    session: BoundarySession,
    collect_s: float,
    stopped_by: str | None,
    command: str | None,
) -> dict[str, Any]:
    """The model, the learning curve and training.json, as far as the run got."""
    env_id, env_kwargs = run["env_id"], run["env_kwargs"]
    net.save(out_dir)
    write_bytes_atomic(out_dir / "learning_curve.csv", curve_csv(CURVE_COLUMNS, rows))
    write_bytes_atomic(out_dir / "learning_curve.png", _curve_png(rows, f"{env_id} {env_kwargs}"))
    sessions = session.sessions(epochs_at_end=len(rows), collect_s=round(collect_s, 2))
    record = {
        "algo": "jacobian",
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "seed": run["seed"],
        "config": asdict(config),
        "task_seeds": seeds,
        "env_steps": config.moves,
        "epochs_done": len(rows),
        "collect_s": round(sum(s["collect_s"] for s in sessions), 2),
        "wall_s": round(sum(s["wall_s"] for s in sessions), 2),
        "sessions": sessions,
        "max_wall_s": session.max_wall_s,
        "stopped_by_wall_clock": session.reached_wall_clock,
        "stopped_by_signal": stopped_by,
        "final_check": dict(zip(CURVE_COLUMNS, rows[-1], strict=True)) if rows else None,
        "command": command,
        "versions": versions(),
        "machine": {"machine": platform.machine(), "torch_threads": 1},
    }
    text = json.dumps(record, indent=2) + "\n"
    write_text_atomic(out_dir / TRAINING_FILE, text)
    return json.loads(text)


def _curve_png(rows: list[tuple], title: str) -> bytes:
    """The learning curve's two panels against the epoch, as PNG bytes: the RMS residual
    (px) and the median and 90th percentile error against the exact J."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = [row[0] for row in rows]
    figure, (left, right) = plt.subplots(1, 2, figsize=(9, 3.5))
    left.plot(epochs, [row[2] for row in rows], marker="o")
    left.set(xlabel="epoch", ylabel="RMS residual of a move (px)", yscale="log")
    right.plot(epochs, [row[3] for row in rows], marker="o", label="median")
    right.plot(epochs, [row[4] for row in rows], marker="o", label="90th percentile")
    right.set(xlabel="epoch", ylabel="|J_hat - J| / |J| (exact J)", yscale="log")
    right.legend()
    figure.suptitle(title, fontsize=9)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    plt.close(figure)
    return buffer.getvalue()
