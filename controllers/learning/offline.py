"""Behaviour cloning from a Minari dataset of a controller's episodes (``pkm-gym
dataset``), for ``pkm-gym train --algo bc --dataset NAME``: the BC of
``controllers.imitation`` with the dataset's (observation, action) pairs as the
labelled states instead of freshly collected ones.

As in ``imitation.collect``, only steps the expert chose in its ``servo`` phase are
labelled (its exploration and gain-boost moves depend on its history, not on the
state: the dataset's ``controller_phase`` info says which). The student sees
``obs["error"]`` (``envs.spaces.error_observation`` of the dataset's goals, the env's
``error_obs`` key) as the imitation students do. The fit is ``imitation.fit``'s refit
of ``gradient_steps`` minibatches, repeated until ``minibatches`` are drawn, all from
the whole dataset; after each refit the student is scored on imitation's 100 fixed
tasks (the learning curve)."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch

from pkm_gym.envs.spaces import error_observation
from pkm_gym.files.atomic_files import write_bytes_atomic
from pkm_gym.registry import MAX_EPISODE_STEPS

from ..models.policy_files import save_policy
from ..models.training_env import EVALUATION_SEEDS_FROM, MAKE_ARGUMENTS
from . import run_info
from .datasets import SOURCE_KEY, dataset_folder, holds_dataset
from .imitation import (
    EVAL_SEED,
    EVAL_TASKS,
    DaggerConfig,
    curve_png,
    fit,
    score_row,
    student_model,
    vector_env,
)
from .learning_curves import curve_csv

if TYPE_CHECKING:
    from stable_baselines3 import PPO

CURVE_COLUMNS = (
    "minibatches",
    "labelled_states",
    "final_at_1px",
    "final_at_5px",
    "median_final_px",
)
#: The phase whose steps are labelled (``imitation.collect``'s rule).
LABELLED_PHASE = "servo"


def open_dataset(name: str) -> Any:
    """The Minari dataset ``name`` (``datasets.dataset_folder``), written by
    ``pkm-gym dataset``; ValueError naming what is missing."""
    import minari

    folder = dataset_folder(name)
    if not holds_dataset(folder):
        raise ValueError(f"--dataset {name}: no Minari dataset at {folder} (MINARI_DATASETS_PATH)")
    dataset = minari.load_dataset(name)
    if SOURCE_KEY not in dataset.storage.metadata:
        raise ValueError(
            f"--dataset {name} was not written by pkm-gym dataset: it has no {SOURCE_KEY!r} "
            "metadata naming its env and no controller phases"
        )
    return dataset


def student_env_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The student's env options: the dataset's, less ``gymnasium.make``'s own
    arguments (its episode length), with ``error_obs``."""
    kept = {key: value for key, value in env_kwargs.items() if key not in MAKE_ARGUMENTS}
    return {**kept, "error_obs": True}


def labelled_pairs(
    dataset: Any, error_scale: np.ndarray
) -> tuple[dict[str, np.ndarray], np.ndarray, list[int], int]:
    """The dataset's servo-phase observations (Dict of (M, ...), with ``error``) and
    actions (M, n) float32, the episodes' seeds and their env steps in all."""
    observations: dict[str, list[np.ndarray]] = {}
    actions: list[np.ndarray] = []
    metadata = dataset.storage.get_episode_metadata(dataset.episode_indices)
    seeds = [int(meta["seed"]) for meta in metadata]
    steps = 0
    for episode in dataset.iterate_episodes():
        phases = np.asarray(episode.infos["controller_phase"]).astype(str)[:-1]
        servo = phases == LABELLED_PHASE
        obs = {key: np.asarray(value)[:-1][servo] for key, value in episode.observations.items()}
        if "error" not in obs:
            obs["error"] = error_observation(obs["achieved_goal"], obs["desired_goal"], error_scale)
        for key, value in obs.items():
            observations.setdefault(key, []).append(value)
        actions.append(np.asarray(episode.actions, dtype=np.float32)[servo])
        steps += len(episode)
    stacked = {key: np.concatenate(value) for key, value in observations.items()}
    return stacked, np.concatenate(actions), seeds, steps


def clone_dataset(
    name: str,
    out_dir: Path,
    minibatches: int | None = None,
    config: DaggerConfig | None = None,
    seed: int = 0,
    command: str | None = None,
) -> dict[str, Any]:
    """Behaviour cloning (module doc) from dataset ``name`` on one CPU thread, for
    ``minibatches`` (default ``config.iterations * config.gradient_steps``; ``config``
    by default ``DaggerConfig()``, whose ``beta_decay``, ``arms`` and ``horizon`` go
    unused: the expert acted throughout, for the dataset's episodes); writes the
    student (safe format), ``learning_curve.csv``/``.png`` and ``training.json`` into
    ``out_dir`` and returns the training record. ValueError for a dataset holding
    tasks of the evaluation stream (seeds from ``EVALUATION_SEEDS_FROM``)."""
    config = DaggerConfig() if config is None else config
    dataset = open_dataset(name)
    made = dataset.storage.metadata[SOURCE_KEY]
    env_id, env_kwargs = made["env_id"], student_env_kwargs(made["env_kwargs"])
    total = config.iterations * config.gradient_steps if minibatches is None else minibatches
    rounds = max(1, -(-total // config.gradient_steps))
    config = replace(config, iterations=rounds, beta_decay=1.0, expert=made["controller"])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    single = gym.make(env_id, **env_kwargs)
    try:
        observations, labels, seeds, env_steps = labelled_pairs(
            dataset, single.unwrapped.reward_fn.scale
        )
        _refuse_evaluation_tasks(name, seeds)
        scoring = vector_env(env_id, env_kwargs, EVAL_TASKS, MAX_EPISODE_STEPS)
        model = student_model(single, config, seed)
        start = time.perf_counter()
        rows = _refits(model, observations, labels, config, total, scoring, generator)
        wall_s = time.perf_counter() - start
        machine = run_info.machine()
    finally:
        torch.set_num_threads(threads)
    save_policy(model, None, out_dir)
    write_bytes_atomic(out_dir / "learning_curve.csv", curve_csv(CURVE_COLUMNS, rows))
    title = f"bc from the dataset {name} ({made['controller']}): {env_id} {env_kwargs}"
    png = curve_png(rows, title, CURVE_COLUMNS, f"minibatches of {config.batch_size}")
    write_bytes_atomic(out_dir / "learning_curve.png", png)
    record = {
        "algo": "bc",
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "seed": seed,
        "config": asdict(config),
        "minibatches": total,
        "dataset": {
            "name": name,
            "folder": str(dataset_folder(name)),
            "episodes": len(seeds),
            "env_steps": env_steps,
            "seeds": made["seeds"],
            SOURCE_KEY: made,
        },
        "env_steps": env_steps,
        "labelled_states": len(labels),
        "task_seeds": sorted(seeds) + [EVAL_SEED],
        "wall_s": round(wall_s, 2),
        "final_eval": dict(zip(CURVE_COLUMNS, rows[-1], strict=True)),
        "eval_seed": EVAL_SEED,
        "command": command,
        "versions": run_info.versions(),
        "machine": machine,
    }
    write_bytes_atomic(out_dir / "training.json", (json.dumps(record, indent=2) + "\n").encode())
    return record


def _refuse_evaluation_tasks(name: str, seeds: list[int]) -> None:
    """ValueError where dataset ``name``'s episode ``seeds`` reach into the evaluation
    stream (``EVALUATION_SEEDS_FROM`` up)."""
    held_out = sorted(s for s in seeds if s >= EVALUATION_SEEDS_FROM)
    if held_out:
        raise ValueError(
            f"--dataset {name} holds tasks of the evaluation stream (seeds from "
            f"{EVALUATION_SEEDS_FROM:,}, e.g. {held_out[0]}): a student trained on them "
            "would be scored on its own training tasks"
        )


def _refits(
    model: PPO,
    observations: dict[str, np.ndarray],
    labels: np.ndarray,
    config: DaggerConfig,
    total: int,
    scoring: gym.vector.VectorEnv,
    generator: torch.Generator,
) -> list[tuple]:
    """The fit (module doc): ``config.iterations`` refits of ``model``'s policy of up to
    ``config.gradient_steps`` minibatches each, ``total`` in all, each scored on the
    ``scoring`` tasks; returns the learning-curve rows, one per refit."""
    rows: list[tuple] = []
    for round_ in range(config.iterations):
        steps = min(config.gradient_steps, total - round_ * config.gradient_steps)
        loss = fit(
            model.policy, observations, labels, replace(config, gradient_steps=steps), generator
        )
        drawn = min(total, (round_ + 1) * config.gradient_steps)
        rows.append((drawn, len(labels), *score_row(model.policy, scoring)))
        print(f"refit {round_}: {rows[-1]}, loss {loss:.3g}", flush=True)
    return rows
