"""SB3 PPO's training rate on the native vector env, in env steps per second, as the
shipped PPO 2M runs train (``controllers/learning/rl_hyperparams.toml`` [ppo] with VecNormalize,
32 arms of the native vector env, the 6-joint command of docs/learned.md, "PPO at 2M
env steps"), each run ``controllers.training.train`` into a scratch folder.

``python -m pkm_gym.benchmarks.checks.ppo_rate`` runs the vector env's compiled step and its
numpy step (``compiled=False``) in turn, ``--repeats`` times each, and prints env
steps/s (steps done over the training's wall time, ``TrainResult.wall_s``) with the
load average. ``--paths default`` passes no ``compiled`` option (for a checkout that
has none).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
#: The env options of docs/learned.md's PPO 2M command (6 joints).
ENV_KWARGS = {
    "n_joints": 6,
    "start_within_rad": 1.0,
    "reward": "log",
    "terminate_on_success": False,
    "error_obs": True,
}
NUM_ENVS = 32  # --num-envs of the same command
#: The vector env's ``compiled`` option of each path (None: not passed).
PATHS = {"compiled": True, "numpy": False, "default": None}


def ppo_rate(path: str, steps: int, seed: int = 0) -> float:
    """Env steps/s of one PPO run of ``steps`` env steps on the vector env's ``path``
    (a key of ``PATHS``)."""
    from pkm_gym.controllers.learning.training import train

    kwargs: dict[str, Any] = dict(ENV_KWARGS)
    if PATHS[path] is not None:
        kwargs["compiled"] = PATHS[path]
    with tempfile.TemporaryDirectory() as folder:
        result = train(
            "ppo", ENV_ID, kwargs, steps, Path(folder), seed=seed, progress=False, num_envs=NUM_ENVS
        )
    return result.steps_done / result.wall_s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=65_536, help="env steps per run")
    parser.add_argument("--repeats", type=int, default=2, help="runs of each path, in turn")
    parser.add_argument("--paths", nargs="+", choices=sorted(PATHS), default=["compiled", "numpy"])
    args = parser.parse_args(argv)
    rates: dict[str, list[float]] = {path: [] for path in args.paths}
    for repeat in range(args.repeats):
        for path in args.paths:
            rates[path].append(ppo_rate(path, args.steps, seed=repeat))
    print("| vector env step | PPO env steps/s (median; min-max) | runs |")
    print("|---|---|---|")
    for path, values in rates.items():
        print(
            f"| {path} | {np.median(values):,.0f} ({min(values):,.0f}-{max(values):,.0f}) | "
            f"{len(values)} |"
        )
    load = ", ".join(f"{value:.2f}" for value in os.getloadavg())
    print(f"\nload average (1, 5, 15 min) at the end: {load}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
