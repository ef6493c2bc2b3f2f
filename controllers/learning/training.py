"""Training stable-baselines3 agents (SAC with hindsight replay, PPO) on pkm-gym envs.

``train`` writes into one folder: the policy in the safe format that ``sb3:FOLDER`` loads
without unpickling (``policy_files``: ``policy.json``, ``policy.safetensors`` and, when
the algorithm normalises, ``vecnormalize.json``), SB3's own ``model.zip`` (no replay
buffer) and ``model_vecnormalize.pkl`` for resuming training with SB3 (pickle files: they
load only with trust), the learning curve (``learning_curve.csv`` and ``.png``) and
``training.json`` (what was run, where, how long). Hyperparameters come from
``rl_hyperparams.toml`` beside this module (``hyperparameters``). A session of a run
(``sb3_session``) trains with the callbacks of ``sb3_callbacks`` (the curve's rows, the
checkpoints) and writes the files of ``sb3_outputs``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from .hyperparameters import check_overrides, hyperparameters, merged, utd_overrides
from .sb3_callbacks import TRAINER
from .sb3_outputs import CURVE_COLUMNS, TrainResult
from .sb3_session import run_session
from .state.checkpoints import DEFAULT_EVERY, read_checkpoint

__all__ = [
    "CURVE_COLUMNS",
    "TRAINER",
    "TrainResult",
    "hyperparameters",
    "resume",
    "train",
    "utd_overrides",
]


def train(
    algo: str,
    env_id: str,
    env_kwargs: dict[str, Any],
    steps: int,
    out_dir: Path,
    seed: int = 0,
    max_wall_s: float | None = None,
    progress: bool = True,
    overrides: dict[str, Any] | None = None,
    num_envs: int = 1,
    command: str | None = None,
    checkpoint_every: int = DEFAULT_EVERY,
    callbacks: list[BaseCallback] | None = None,
) -> TrainResult:
    """Train ``algo`` on ``gymnasium.make(env_id, **env_kwargs)`` for ``steps`` env steps
    (stopping early after ``max_wall_s`` s of wall time) on one CPU thread, and write the
    model and its records into ``out_dir``. ``overrides`` replace entries of the
    hyperparameter table (nested tables key by key), e.g. a lower ``learning_starts``.
    ``num_envs`` > 1 steps that many arms of the native vector env together (kinematic
    control and model features only; PPO's rollout is then ``n_steps * num_envs``).
    ``command``, the command line that ran it, goes into ``training.json``. A checkpoint
    (``checkpoints``) is written at the first rollout boundary, then at the first after
    every ``checkpoint_every`` env steps, and on SIGINT or SIGTERM, which stop the run
    at the next boundary; ``resume`` continues it. ``callbacks``: SB3 callbacks called
    after the run's own."""
    check_overrides(algo, overrides or {})
    hp = merged(hyperparameters(algo), overrides or {})
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    run = {
        "algo": algo,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "seed": seed,
        "num_envs": num_envs,
        "steps": steps,
        "hyperparameters": hp,
    }
    return run_session(
        run, Path(out_dir), None, max_wall_s, progress, command, checkpoint_every, callbacks
    )


def resume(
    out_dir: Path,
    steps: int | None = None,
    max_wall_s: float | None = None,
    progress: bool = True,
    command: str | None = None,
    checkpoint_every: int = DEFAULT_EVERY,
    callbacks: list[BaseCallback] | None = None,
) -> TrainResult:
    """Continue the run whose checkpoint is in ``out_dir`` to its ``steps`` (or to
    ``steps``, when given: at least the steps done) as ``train`` would have gone on:
    the same env steps, the same networks. ValueError if ``out_dir`` holds no
    checkpoint of this trainer, or the run is already complete."""
    checkpoint = read_checkpoint(out_dir)
    if checkpoint.record.get("trainer") != TRAINER:
        raise ValueError(
            f"{out_dir} holds a checkpoint of {checkpoint.record.get('trainer')!r}, "
            f"not of a stable-baselines3 run"
        )
    run = dict(checkpoint.record["run"])
    done = int(checkpoint.record["steps_done"])
    run["steps"] = run["steps"] if steps is None else steps
    if run["steps"] <= done:
        raise ValueError(
            f"the run in {out_dir} has done {done} env steps of {run['steps']}: give "
            "--steps above that to train on"
        )
    return run_session(
        run, Path(out_dir), checkpoint, max_wall_s, progress, command, checkpoint_every, callbacks
    )
