"""Training stable-baselines3 agents (SAC with hindsight replay, PPO) on pkm-gym envs.

``train`` writes into one folder: the policy in the safe format that ``sb3:FOLDER`` loads
without unpickling (``policy_files``: ``policy.json``, ``policy.safetensors`` and, when
the algorithm normalises, ``vecnormalize.json``), SB3's own ``model.zip`` (no replay
buffer) and ``model_vecnormalize.pkl`` for resuming training with SB3 (pickle files: they
load only with trust), the learning curve (``learning_curve.csv`` and ``.png``) and
``training.json`` (what was run, where, how long). Hyperparameters come from
``rl_hyperparams.toml`` beside this module.
"""

from __future__ import annotations

import copy
import importlib.util
import inspect
import io
import json
import os
import pickle
import platform
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import PPO, SAC, HerReplayBuffer
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ProgressBarCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

import pkm_gym  # noqa: F401  (registers the env ids; sets the headless GL default)
from pkm_gym.atomic_files import write_bytes_atomic

from ..models.policy_files import save_policy
from .learning_curves import curve_csv
from .state.checkpoints import (
    DEFAULT_EVERY,
    Checkpoint,
    StopSignals,
    has_checkpoint,
    read_checkpoint,
    write_checkpoint,
)
from .state.sb3_state import EpisodeLog, run_state, set_run_state

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

HYPERPARAMS_FILE = Path(__file__).with_name("rl_hyperparams.toml")
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"sac": SAC, "ppo": PPO}
REPLAY_BUFFERS = {"HerReplayBuffer": HerReplayBuffer}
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


#: The JAX algorithms of the sbx extra (``sbx_training``), trained by ``train`` too:
#: ``--algo`` name -> the sbx class's name.
SBX_ALGORITHMS = {"sbx-sac": "SAC", "sbx-tqc": "TQC", "sbx-crossq": "CrossQ"}


def hyperparameters(algo: str) -> dict[str, Any]:
    """The hyperparameter table of ``algo`` (``"sac"``, ``"ppo"`` or one of
    ``SBX_ALGORITHMS``) from the TOML file."""
    valid = sorted(ALGORITHMS) + list(SBX_ALGORITHMS)
    if algo not in valid:
        raise ValueError(f"unknown algo {algo!r}; valid: {valid}")
    with HYPERPARAMS_FILE.open("rb") as file:
        tables = tomllib.load(file)
    return copy.deepcopy(tables[algo])


def utd_overrides(
    algo: str, ratio: float, num_envs: int, overrides: dict[str, Any]
) -> dict[str, Any]:
    """The ``gradient_steps`` that give ``ratio`` gradient steps per env step on
    ``num_envs`` arms (``train_freq`` steps of them between updates, from ``overrides``
    or the table); ValueError for PPO, or where that count is not whole."""
    if algo == "ppo" or algo not in ALGORITHMS and algo not in SBX_ALGORITHMS:
        raise ValueError(f"an update-to-data ratio is for sac and sbx-*, not {algo!r}")
    train_freq = overrides.get("train_freq", hyperparameters(algo).get("train_freq", 1))
    if not isinstance(train_freq, int):
        raise ValueError("an update-to-data ratio needs an integer train_freq (env steps)")
    steps = ratio * train_freq * num_envs
    if steps < 1 or abs(steps - round(steps)) > 1e-9:
        raise ValueError(
            f"an update-to-data ratio of {ratio:g} on {num_envs} arm(s) with train_freq "
            f"{train_freq} is {steps:g} gradient steps per update: it must be a whole number"
        )
    return {"gradient_steps": int(round(steps))}


def _check_overrides(algo: str, overrides: dict[str, Any]) -> None:
    """ValueError naming an override that is neither a hyperparameter of the table nor an
    argument of the algorithm's constructor."""
    table = hyperparameters(algo)
    if algo in SBX_ALGORITHMS:
        from .sbx_training import sbx_class

        cls: type = sbx_class(algo)
    else:
        cls = ALGORITHMS[algo]
    known = set(table) | set(inspect.signature(cls.__init__).parameters) - {"self", "env"}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(
            f"unknown hyperparameter {unknown[0]!r} for {algo}; valid: {sorted(known)}"
        )


def _merged(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` updated with ``overrides``; nested tables are updated key by key."""
    merged = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


class _EpisodeRecorder(BaseCallback):
    """One row per finished episode: timesteps so far, return, length, is_success."""

    def __init__(self, rows: list[tuple[int, float, int, bool]] | None = None) -> None:
        super().__init__()
        self.rows: list[tuple[int, float, int, bool]] = list(rows or [])

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:  # Monitor's summary, in the info of an episode's last step
                episode = info["episode"]
                success = bool(info.get("is_success", False))
                self.rows.append(
                    (self.num_timesteps, float(episode["r"]), int(episode["l"]), success)
                )
        return True


def _build_env(
    env_id: str, env_kwargs: dict[str, Any], hp: dict[str, Any], num_envs: int = 1
) -> VecEnv:
    """One Monitor-wrapped env, or ``num_envs`` > 1 arms of the native vector env."""
    if num_envs > 1:
        from pkm_gym.envs.sb3_vector import make_sb3_vector_env

        venv: VecEnv = VecMonitor(make_sb3_vector_env(env_id, num_envs, **env_kwargs))
    else:
        venv = DummyVecEnv([lambda: EpisodeLog(Monitor(gym.make(env_id, **env_kwargs)))])
    if "normalize" in hp:
        # Rewards are scaled by the spread of returns discounted as the algorithm does.
        discount = {"gamma": hp["gamma"]} if "gamma" in hp else {}
        venv = VecNormalize(venv, **{**discount, **hp["normalize"]})
    return venv


def _build_model(algo: str, hp: dict[str, Any], venv: VecEnv, seed: int) -> BaseAlgorithm:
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


def _curve_csv(rows: list[tuple[int, float, int, bool]]) -> bytes:
    formatted = ((steps, f"{ret:.6g}", length, int(ok)) for steps, ret, length, ok in rows)
    return curve_csv(CURVE_COLUMNS, formatted)


def _rolling_mean(values: np.ndarray) -> np.ndarray:
    """Mean of each value and up to ``ROLLING_EPISODES - 1`` before it."""
    sums = np.cumsum(np.insert(values.astype(float), 0, 0.0))
    ends = np.arange(1, len(values) + 1)
    starts = np.maximum(ends - ROLLING_EPISODES, 0)
    return (sums[ends] - sums[starts]) / (ends - starts)


def _curve_png(rows: list[tuple[int, float, int, bool]], title: str) -> bytes:
    """Episode return and success rate (rolling means) against env steps, as PNG bytes."""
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
    returns_axes.set_ylabel("episode return\n(sum of -RMS px / half diagonal px)")
    returns_axes.legend(loc="lower right", fontsize="small")
    success_axes.plot(steps, _rolling_mean(successes), color="C2")
    success_axes.set_ylim(-0.05, 1.05)
    success_axes.set_ylabel(f"success rate\n({label})")
    success_axes.set_xlabel("env steps (timesteps)")
    if not rows:
        returns_axes.text(
            0.5, 0.5, "no finished episode", ha="center", transform=returns_axes.transAxes
        )
    figure.suptitle(title, fontsize="medium")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _versions() -> dict[str, str]:
    return {
        "python": platform.python_version(),
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gym.__version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "pkm_gym": pkm_gym.__version__,
    }


def _machine() -> dict[str, Any]:
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
    }


def _progress_bar_available() -> bool:
    """SB3's progress bar needs tqdm and rich."""
    return all(importlib.util.find_spec(name) for name in ("tqdm", "rich"))


#: What a checkpoint of this trainer says it is (``checkpoint.json``'s ``trainer``).
TRAINER = "sb3"


class _Stopped(KeyboardInterrupt):
    """Training stopped at a checkpoint (a signal, or the wall-clock limit)."""


class _Checkpointer(BaseCallback):
    """At each rollout boundary (the start of a rollout: the policy updated, no step of
    the rollout taken; for SAC every env step), writes a checkpoint when ``every`` env
    steps have passed since the last one (and at the first boundary of a new run), and
    after one stops training (``_Stopped``) once a stop signal came or ``max_wall_s``
    passed."""

    def __init__(
        self,
        out_dir: Path,
        run: dict[str, Any],
        recorder: _EpisodeRecorder,
        sessions: list[dict[str, Any]],
        every: int,
        max_wall_s: float | None,
        signals: StopSignals,
        saved_at: int | None,
    ) -> None:
        super().__init__()
        self.out_dir, self.run, self.recorder, self.sessions = out_dir, run, recorder, sessions
        self.every, self.max_wall_s, self.signals = every, max_wall_s, signals
        self.saved_at = saved_at
        self.reached_wall_clock = False
        self._start = time.perf_counter()
        self._started = time.strftime("%Y-%m-%d %H:%M:%S")

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()

    def wall_s(self) -> float:
        return time.perf_counter() - self._start

    def _on_rollout_start(self) -> None:
        if self.max_wall_s is not None and self.wall_s() >= self.max_wall_s:
            self.reached_wall_clock = True
        stop = self.reached_wall_clock or self.signals.signum is not None
        steps = self.model.num_timesteps
        if self.saved_at is None or steps - self.saved_at >= self.every or stop:
            self.save()
        if stop:
            raise _Stopped

    def _on_step(self) -> bool:
        return True

    def save(self) -> None:
        """Write a checkpoint of the run as it is now (unless one of this step exists)."""
        steps = int(self.model.num_timesteps)
        if self.saved_at == steps and has_checkpoint(self.out_dir):
            return
        state, arrays = run_state(self.model)
        record = {
            "trainer": TRAINER,
            "run": self.run,
            "steps_done": steps,
            "rows": self.recorder.rows,
            "sessions": self.sessions + [self.session()],
            "state": state,
            "versions": _versions(),
        }
        write_checkpoint(self.out_dir, record, arrays, steps)
        self.saved_at = steps

    def session(self) -> dict[str, Any]:
        """This session: when it began, its wall time (s) and env steps so far."""
        return {
            "started": self._started,
            "wall_s": round(self.wall_s(), 2),
            "steps_at_end": int(self.model.num_timesteps),
        }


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
    _check_overrides(algo, overrides or {})
    hp = _merged(hyperparameters(algo), overrides or {})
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
    return _session(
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
    return _session(
        run, Path(out_dir), checkpoint, max_wall_s, progress, command, checkpoint_every, callbacks
    )


def _run_hyperparameters(run: dict[str, Any]) -> dict[str, Any]:
    """The hyperparameters the run's model is built with: the table (and overrides) of
    ``run``, for an sbx algorithm with ``learning_starts`` raised where hindsight replay
    needs it (``sbx_training.effective_hyperparameters``; sbx's install checked first)."""
    hp = run["hyperparameters"]
    if run["algo"] not in SBX_ALGORITHMS:
        return hp
    from .sbx_training import effective_hyperparameters, sbx_class

    sbx_class(run["algo"])  # the install check, before an env is built
    return effective_hyperparameters(hp, run["env_id"], run["env_kwargs"], run["num_envs"])


def _session(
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
    hp = _run_hyperparameters(run)
    out_dir.mkdir(parents=True, exist_ok=True)
    venv = _build_env(env_id, env_kwargs, hp, run["num_envs"])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        model = _build_model(algo, hp, venv, run["seed"])
        rows, sessions, saved_at = [], [], None
        if checkpoint is not None:
            set_run_state(model, checkpoint.record["state"], checkpoint.arrays)
            rows = [tuple(row) for row in checkpoint.record["rows"]]
            sessions = list(checkpoint.record["sessions"])
            saved_at = int(checkpoint.record["steps_done"])
        recorder = _EpisodeRecorder(rows)
        with StopSignals() as signals:
            saver = _Checkpointer(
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
            except _Stopped:
                for bar in extra:
                    bar.on_training_end()
            saver.save()  # the end of a run is a rollout boundary too
            stopped_by = signals.signum
        machine = _machine()
    finally:
        torch.set_num_threads(threads)
        venv.close()
    sessions = saver.sessions + [saver.session()]
    return _write_outputs(
        run, out_dir, model, venv, recorder.rows, sessions, saver, stopped_by, command, machine
    )


def _write_outputs(
    run: dict[str, Any],
    out_dir: Path,
    model: BaseAlgorithm,
    venv: VecEnv,
    rows: list[tuple[int, float, int, bool]],
    sessions: list[dict[str, Any]],
    saver: _Checkpointer,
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
    write_bytes_atomic(png_path, _curve_png(rows, f"{algo.upper()} on {env_id} {env_kwargs}"))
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
        "versions": _versions(),
        "machine": machine,
    }
    if algo in SBX_ALGORITHMS:
        record = sbx_record(record, model, _run_hyperparameters(run))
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
