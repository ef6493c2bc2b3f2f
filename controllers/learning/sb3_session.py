"""One session of an SB3 or sbx run (``training``): its env and model built, its state
restored where it resumes from a checkpoint, trained on one CPU thread with the run's
callbacks (``sb3_callbacks``), and its files written (``sb3_outputs``)."""

from __future__ import annotations

import copy
import importlib.util
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ProgressBarCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

import pkm_gym  # noqa: F401  (registers the env ids; sets the headless GL default)

from . import run_info
from .hyperparameters import ALGORITHMS, REPLAY_BUFFERS, SBX_ALGORITHMS, run_hyperparameters
from .sb3_callbacks import Checkpointer, EpisodeRecorder, Stopped
from .sb3_outputs import TrainResult, write_outputs
from .state.checkpoints import Checkpoint, StopSignals
from .state.sb3_state import EpisodeLog, set_run_state


def build_env(
    env_id: str, env_kwargs: dict[str, Any], hp: dict[str, Any], num_envs: int = 1
) -> VecEnv:
    """One Monitor-wrapped env, or ``num_envs`` > 1 arms of the native vector env."""
    if num_envs > 1:
        from pkm_gym.envs.vector.sb3_vector import make_sb3_vector_env

        venv: VecEnv = VecMonitor(make_sb3_vector_env(env_id, num_envs, **env_kwargs))
    else:
        venv = DummyVecEnv([lambda: EpisodeLog(Monitor(gym.make(env_id, **env_kwargs)))])
    if "normalize" in hp:
        # Rewards are scaled by the spread of returns discounted as the algorithm does.
        discount = {"gamma": hp["gamma"]} if "gamma" in hp else {}
        venv = VecNormalize(venv, **{**discount, **hp["normalize"]})
    return venv


def build_model(algo: str, hp: dict[str, Any], venv: VecEnv, seed: int) -> BaseAlgorithm:
    """The model of ``algo`` (SB3's, or sbx's for an sbx algorithm) on ``venv``, seeded,
    on the CPU, with a logger that writes nothing (SB3's default makes a folder in the
    temporary directory at every ``learn``)."""
    model = _new_model(algo, hp, venv, seed)
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def _new_model(algo: str, hp: dict[str, Any], venv: VecEnv, seed: int) -> BaseAlgorithm:
    if algo in SBX_ALGORITHMS:
        from .sbx_training import build_sbx_model

        return build_sbx_model(algo, hp, venv, seed)
    # A copy: SB3 adds entries to the policy_kwargs it is given.
    kwargs = {k: copy.deepcopy(v) for k, v in hp.items() if k not in ("policy", "normalize")}
    if "replay_buffer_class" in kwargs:
        name = kwargs["replay_buffer_class"]
        if name not in REPLAY_BUFFERS:
            raise ValueError(f"unknown replay_buffer_class {name!r}; valid: {list(REPLAY_BUFFERS)}")
        kwargs["replay_buffer_class"] = REPLAY_BUFFERS[name]
    return ALGORITHMS[algo](hp["policy"], venv, seed=seed, device="cpu", verbose=0, **kwargs)


def _progress_bar_available() -> bool:
    """SB3's progress bar needs tqdm and rich."""
    return all(importlib.util.find_spec(name) for name in ("tqdm", "rich"))


def run_session(
    run: dict[str, Any],
    out_dir: Path,
    checkpoint: Checkpoint | None,
    max_wall_s: float | None,
    progress: bool,
    command: str | None,
    checkpoint_every: int,
    callbacks: list[BaseCallback] | None,
) -> TrainResult:
    """One session of a run: from its start, or from ``checkpoint``; then its files."""
    if max_wall_s is not None and max_wall_s < 0:
        raise ValueError(f"max_wall_s must be >= 0 or None, got {max_wall_s}")
    if checkpoint_every < 1:
        raise ValueError(f"checkpoint_every must be >= 1 env step, got {checkpoint_every}")
    algo, env_id, env_kwargs = run["algo"], run["env_id"], run["env_kwargs"]
    hp = run_hyperparameters(run)
    out_dir.mkdir(parents=True, exist_ok=True)
    venv = build_env(env_id, env_kwargs, hp, run["num_envs"])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        model = build_model(algo, hp, venv, run["seed"])
        rows, sessions, saved_at = [], [], None
        if checkpoint is not None:
            set_run_state(model, checkpoint.record["state"], checkpoint.arrays)
            rows = [tuple(row) for row in checkpoint.record["rows"]]
            sessions = list(checkpoint.record["sessions"])
            saved_at = int(checkpoint.record["steps_done"])
        recorder = EpisodeRecorder(rows)
        with StopSignals() as signals:
            saver = Checkpointer(
                out_dir, run, recorder, sessions, checkpoint_every, max_wall_s, signals, saved_at
            )
            extra = [ProgressBarCallback()] if progress and _progress_bar_available() else []
            every = CallbackList([recorder, saver, *extra, *(callbacks or [])])
            try:
                model.learn(
                    total_timesteps=run["steps"] - model.num_timesteps,
                    callback=every,
                    reset_num_timesteps=checkpoint is None,
                )
            except Stopped:
                for bar in extra:
                    bar.on_training_end()
            saver.save()  # the end of a run is a rollout boundary too
            stopped_by = signals.signum
        machine = run_info.machine()
    finally:
        torch.set_num_threads(threads)
        venv.close()
    sessions = saver.sessions + [saver.session()]
    return write_outputs(
        run, out_dir, model, venv, recorder.rows, sessions, saver, stopped_by, command, machine
    )
