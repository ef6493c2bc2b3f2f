"""Which env a learned model may run on: the env id and options its ``training.json``
records must be the env's, but for those of the task (``FREE_OPTIONS``). No learning
library is needed to check it."""

from __future__ import annotations

import dataclasses
import inspect
import json
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym

from pkm_gym.envs.options import EnvOptions

#: What ``pkm-gym train`` records about the run, the env id and kwargs among it.
TRAINING_FILE = "training.json"
#: Env options that a policy may run with other values of than it was trained with: the
#: task distribution and its scoring, noise, rendering and privileged info. Every other
#: option (robot, camera, joints, features, landmarks, control, image size, step size)
#: sets what the policy sees or what its action does, and must match.
FREE_OPTIONS = frozenset(
    {
        "start_within_rad",
        "success_px",
        "reward",
        "failure_reward",
        "terminate_on_success",
        "margin_px",
        "pixel_noise",
        "camera_jitter_m",
        "camera_jitter_rad",
        "render_mode",
        "render_camera",
        "render_overlay",
        "privileged_info",
    }
)
#: Options whose part of the observation the controller computes from the rest when
#: the env lacks it: ``error_obs`` (``obs["error"]`` from the achieved and desired goal).
DERIVED_OPTIONS = frozenset({"error_obs"})
#: Keyword arguments of ``gymnasium.make`` itself, not options of the env.
MAKE_ARGUMENTS = frozenset(inspect.signature(gym.make).parameters) - {"id", "kwargs"}


def _settings(env_id: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    """The options, defaults included, that ``gymnasium.make(env_id, **kwargs)`` builds
    its env with, as JSON values, less the ``FREE_OPTIONS``."""
    given = {key: value for key, value in kwargs.items() if key not in MAKE_ARGUMENTS}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # records keep renamed options
        options = EnvOptions.from_kwargs(**{**gym.spec(env_id).kwargs, **given})
    settings = json.loads(json.dumps(dataclasses.asdict(options)))
    skipped = FREE_OPTIONS | DERIVED_OPTIONS
    return {key: value for key, value in settings.items() if key not in skipped}


def check_training_env(record_path: Path, env: gym.Env) -> None:
    """ValueError unless ``env`` has the id of the env recorded in ``record_path`` (a
    ``training.json``) and the same options, but for the ``FREE_OPTIONS``."""
    try:
        record = json.loads(record_path.read_text())
        trained_id, trained_kwargs = record["env_id"], dict(record.get("env_kwargs", {}))
    except (OSError, ValueError, TypeError, KeyError) as error:
        raise ValueError(f"cannot read the env id and kwargs in {record_path}: {error}") from error
    model = record_path.parent
    if env.spec is None:
        raise ValueError(f"the model at {model} runs only on an env made with gymnasium.make")
    if trained_id != env.spec.id:
        raise ValueError(f"the model at {model} was trained on {trained_id}, not {env.spec.id}")
    try:
        trained = _settings(trained_id, trained_kwargs)
    except Exception as error:  # gymnasium's errors for unregistered ids; bad options
        raise ValueError(f"{record_path}: not the options of {trained_id}: {error}") from error
    running = _settings(env.spec.id, env.spec.kwargs)
    differ = sorted(key for key in trained if trained[key] != running.get(key))
    if differ:
        was = ", ".join(f"{key}={trained.get(key)!r}" for key in differ)
        has = ", ".join(f"{key}={running.get(key)!r}" for key in differ)
        raise ValueError(f"the model at {model} was trained with {was}; this env has {has}")


#: Single-env seeds at or above this are the evaluation stream (the ``heldout`` suite);
#: no trainer resets an env with one of them.
EVALUATION_SEEDS_FROM = 1_000_000


def task_seeds(record: dict[str, Any]) -> set[int]:
    """The seeds every env reset of a training run drew its tasks from, read from its
    ``training.json`` record: a learned Jacobian lists them (``task_seeds``); DAgger
    seeds its vector env with ``seed * 1000 + iteration`` and scores on its own
    ``eval_seed`` (10,000 where the record predates the key); SB3 seeds env i of its
    ``num_envs`` with ``seed + i`` (a native vector env with ``seed`` alone)."""
    algo, seed = record["algo"], int(record["seed"])
    if "task_seeds" in record:
        return {int(value) for value in record["task_seeds"]}
    if algo in ("dagger", "bc"):
        iterations = int(record["config"]["iterations"])
        return {seed * 1000 + i for i in range(iterations)} | {int(record.get("eval_seed", 10_000))}
    return {seed + i for i in range(int(record.get("num_envs", 1)))}
