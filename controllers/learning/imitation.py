"""DAgger (Ross, Gordon and Bagnell 2011) and behaviour cloning of a controller into a
stable-baselines3 policy, so that the student saves in the safe format (``policy_files``)
and loads as ``sb3:FOLDER``.

The expert is a controller spec (default ``pkm``, which reads no privileged information,
so the student is calibration-free too; ``ibvs-exact``, the exact Gauss-Newton step read
from the simulator, teaches the upper bound of what imitation can reach). Data come
from the native vector env: one expert instance per arm observes every (obs, info) of
the arm's episode, whoever acts, and its proposal for that obs is the label. How the
stateful expert stays consistent while the student drives:

* its Kalman filter updates from the joint displacement read from the observation's
  encoders, so it tracks the motion actually made, the student's included;
* its exploration and gain-boost moves depend on its history, not on the state, so in
  those phases the expert's own move is executed and not labelled (a memoryless student
  cannot learn them); only ``servo`` steps are labelled;
* in ``servo`` steps the executed action is the expert's with probability beta, else the
  student's (the DAgger mixture), beta = ``beta_decay ** iteration``: 1 at iteration 0
  (behaviour cloning), then decaying. ``beta_decay=1`` is behaviour cloning throughout.

Arms collect without termination on success (so holding at the goal is in the data) for
``horizon`` steps. After each iteration the student is refitted (mean squared error of
its deterministic action against the labels, on all data so far) and scored on 100
fixed tasks of the env as given (final-step error), which makes the learning curve.
"""

from __future__ import annotations

import io
import json
import textwrap
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import DummyVecEnv

from pkm_gym.files.atomic_files import write_bytes_atomic
from pkm_gym.registry import MAX_EPISODE_STEPS

from ..base import Controller
from ..models.policy_files import save_policy
from ..registry import make
from . import run_info
from .learning_curves import curve_csv
from .state.boundary_session import BoundarySession
from .state.checkpoints import (
    Checkpoint,
    StopSignals,
    read_checkpoint,
    settings_from_json,
    write_checkpoint,
)
from .state.imitation_state import Progress, run_state, set_run_state

CURVE_COLUMNS = (
    "env_steps",
    "labelled_states",
    "beta",
    "final_at_1px",
    "final_at_5px",
    "median_final_px",
    "fresh_loss_goal",
    "fresh_loss_off",
)
#: Arms (fixed tasks) of the evaluation after each iteration, and their seed.
EVAL_TASKS, EVAL_SEED = 100, 10_000


@dataclass(frozen=True)
class DaggerConfig:
    """Budget and fitting settings (sources in ``docs/learned.md``)."""

    iterations: int = 10
    arms: int = 64  # episodes collected per iteration, one per vector-env arm
    horizon: int = 80  # env steps per collected episode
    beta_decay: float = 0.5  # expert share in iteration i: beta_decay ** i
    gradient_steps: int = 2000  # minibatches per refit, drawn from all data so far
    batch_size: int = 256
    learning_rate: float = 1e-3  # Adam
    net_arch: tuple[int, ...] = (256, 256)
    expert: str = "pkm"
    #: Loss weight of the labelled states at the goal (RMS error <= ``goal_px``) against
    #: 1 for the rest: below 1 down-weights the holds that fill most of the data.
    goal_weight: float = 1.0
    goal_px: float = 1.0
    #: A refit draws at least this many passes over the data so far (its minibatches
    #: grow with the data), and at least ``gradient_steps``; 0: ``gradient_steps`` only.
    refit_epochs: float = 0.0

    def __post_init__(self) -> None:
        for name in ("iterations", "arms", "horizon", "gradient_steps", "batch_size"):
            _check_setting(name, getattr(self, name), whole=True, least=1)
        for name in ("learning_rate", "goal_weight"):
            _check_setting(name, getattr(self, name), above=0)
        for name in ("beta_decay", "goal_px", "refit_epochs"):
            _check_setting(name, getattr(self, name), least=0)
        if self.beta_decay > 1:
            raise ValueError(f"DAgger's beta_decay must be at most 1, not {self.beta_decay!r}")
        if not self.net_arch:
            raise ValueError("DAgger's net_arch must name at least one layer")
        for width in self.net_arch:
            _check_setting("net_arch", width, whole=True, least=1)

    def refit_steps(self, labelled: int) -> int:
        """Minibatches of the refit on ``labelled`` states."""
        passes = int(np.ceil(self.refit_epochs * labelled / self.batch_size))
        return max(self.gradient_steps, passes)

    def weights(self, errors_px: np.ndarray) -> np.ndarray | None:
        """The loss weights of states with these RMS errors (px; NaN, unknown: off the
        goal), or None where every weight is 1."""
        if self.goal_weight == 1.0:
            return None
        at_goal = np.asarray(errors_px) <= self.goal_px
        return np.where(at_goal, self.goal_weight, 1.0).astype(np.float32)


def _check_setting(
    name: str,
    value: Any,
    whole: bool = False,
    least: float | None = None,
    above: float | None = None,
) -> None:
    """ValueError unless ``value`` is a finite number (a whole one if ``whole``), at
    least ``least`` and above ``above`` where given."""
    kinds = int if whole else int | float
    if isinstance(value, bool) or not isinstance(value, kinds) or not np.isfinite(value):
        raise ValueError(
            f"DAgger's {name} must be a {'whole' if whole else 'finite'} number, not {value!r}"
        )
    if (least is not None and value < least) or (above is not None and value <= above):
        bound = f">= {least}" if least is not None else f"> {above}"
        raise ValueError(f"DAgger's {name} must be {bound}, not {value!r}")


def _arm(batch: dict[str, np.ndarray], i: int) -> dict[str, np.ndarray]:
    return {key: value[i] for key, value in batch.items()}


def vector_env(
    env_id: str, env_kwargs: dict[str, Any], arms: int, horizon: int
) -> gym.vector.VectorEnv:
    """The native vector env of ``arms`` arms of ``env_id``, episodes of ``horizon`` steps."""
    return gym.make_vec(
        env_id,
        num_envs=arms,
        vectorization_mode="vector_entry_point",
        max_episode_steps=horizon,
        **env_kwargs,
    )


def collecting_kwargs(env_kwargs: dict[str, Any], expert: Controller) -> dict[str, Any]:
    """The options of the env DAgger collects on: ``env_kwargs`` without termination on
    success, and with the privileged info an oracle expert (``ibvs-exact``) reads; the
    student sees the same observations either way (the info is not observed)."""
    kwargs = {**env_kwargs, "terminate_on_success": False}
    return (kwargs | {"privileged_info": True}) if expert.privileged else kwargs


def student_actions(policy: ActorCriticPolicy, obs: dict[str, np.ndarray]) -> np.ndarray:
    """Deterministic actions (N, n) in [-1, 1] of ``policy`` for a batch of observations."""
    with torch.no_grad():
        return np.clip(policy.predict(obs, deterministic=True)[0], -1.0, 1.0)


def collect(
    vector: gym.vector.VectorEnv,
    experts: list[Controller],
    policy: ActorCriticPolicy | None,
    beta: float,
    rng: np.random.Generator,
    seed: int,
) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, int]:
    """One episode per arm (to the vector env's step limit or a failure) with the DAgger
    mixture (module doc): the labelled observations (Dict of (M, ...)), their expert
    actions (M, n), their RMS image errors (M,) (px, the info's ``rms_px``) and the env
    steps taken."""
    obs, info = vector.reset(seed=seed)
    active = np.ones(vector.num_envs, dtype=bool)
    for i, expert in enumerate(experts):
        expert.reset(_arm(obs, i), _arm(info, i))
    observations: list[dict[str, np.ndarray]] = []
    labels: list[np.ndarray] = []
    errors: list[float] = []
    steps = 0
    while active.any():
        student = student_actions(policy, obs) if policy is not None else None
        actions = np.zeros(vector.action_space.shape)
        for i in np.flatnonzero(active):
            label = experts[i].act(_arm(obs, i), _arm(info, i))
            actions[i] = label
            if experts[i].phase == "servo":
                observations.append(_arm(obs, i))
                labels.append(label)
                errors.append(float(info["rms_px"][i]))
                if student is not None and rng.random() >= beta:
                    actions[i] = student[i]
        obs, _, terminated, truncated, info = vector.step(actions)
        steps += int(active.sum())
        active &= ~(terminated | truncated)
    stacked = {key: np.stack([o[key] for o in observations]) for key in observations[0]}
    labelled = np.array(labels, dtype=np.float32)
    return stacked, labelled, np.array(errors, dtype=np.float32), steps


def fit(
    policy: ActorCriticPolicy,
    observations: dict[str, np.ndarray],
    labels: np.ndarray,
    config: DaggerConfig,
    generator: torch.Generator,
    weights: np.ndarray | None = None,
) -> float:
    """Fit ``policy``'s deterministic action to ``labels`` (mean squared error, each
    state's weighted by ``weights`` where given, Adam, ``config.gradient_steps``
    minibatches drawn uniformly); returns the mean loss of the last 100 minibatches."""
    inputs = {key: torch.as_tensor(value) for key, value in observations.items()}
    targets = torch.as_tensor(labels)
    weighting = None if weights is None else torch.as_tensor(weights)
    optimiser = torch.optim.Adam(policy.parameters(), lr=config.learning_rate)
    policy.set_training_mode(True)
    losses = []
    for _ in range(config.gradient_steps):
        index = torch.randint(len(targets), (config.batch_size,), generator=generator)
        actions = policy.get_distribution({k: v[index] for k, v in inputs.items()}).mode()
        squared = (actions - targets[index]) ** 2
        if weighting is None:
            loss = torch.mean(squared)
        else:
            w = weighting[index]
            loss = torch.sum(squared.mean(dim=1) * w) / torch.sum(w)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(float(loss.detach()))
    policy.set_training_mode(False)
    return float(np.mean(losses[-100:]))


def fresh_losses(
    policy: ActorCriticPolicy,
    observations: dict[str, np.ndarray],
    labels: np.ndarray,
    errors_px: np.ndarray,
    goal_px: float,
) -> tuple[float | None, float | None]:
    """The student's mean squared error on states it has not been fitted to (a newly
    collected batch), at the goal (RMS error <= ``goal_px``) and off it; None where the
    batch holds no such state."""
    mse = np.mean((student_actions(policy, observations) - labels) ** 2, axis=1)
    at_goal = errors_px <= goal_px
    return tuple(
        round(float(mse[part].mean()), 6) if part.any() else None for part in (at_goal, ~at_goal)
    )


def evaluate(policy: ActorCriticPolicy, vector: gym.vector.VectorEnv) -> np.ndarray:
    """Final-step RMS errors (px) of ``policy`` on the vector env's ``EVAL_SEED`` tasks,
    one episode per arm to its end (an arm that ended keeps its last error)."""
    obs, info = vector.reset(seed=EVAL_SEED)
    final = np.array(info["rms_px"], dtype=float)
    active = np.ones(vector.num_envs, dtype=bool)
    while active.any():
        obs, _, terminated, truncated, info = vector.step(student_actions(policy, obs))
        final[active] = info["rms_px"][active]
        active &= ~(terminated | truncated)
    return final


def curve_png(
    rows: list[tuple],
    title: str,
    columns: tuple[str, ...] = CURVE_COLUMNS,
    xlabel: str = "env steps (collection, expert's exploration included)",
) -> bytes:
    """The learning curve: the shares within 5 and 1 px against ``columns[0]``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.4, 4.0), dpi=100, layout="constrained")
    FigureCanvasAgg(figure)
    axis = figure.subplots()
    steps, at_5, at_1 = (
        np.array([row[columns.index(column)] for row in rows], dtype=float)
        for column in (columns[0], "final_at_5px", "final_at_1px")
    )
    axis.plot(steps, at_5, "o-", color="C0", label="final error <= 5 px")
    axis.plot(steps, at_1, "s-", color="C2", label="final error <= 1 px")
    axis.set_ylim(-0.02, 1.02)
    axis.set_xlabel(xlabel)
    axis.set_ylabel(f"fraction of {EVAL_TASKS} fixed tasks")
    axis.grid(alpha=0.3)
    axis.legend()
    axis.set_title(textwrap.fill(title, 90), fontsize=8)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def student_model(single: gym.Env, config: DaggerConfig, seed: int) -> PPO:
    """The student: a PPO ``MultiInputPolicy`` on ``single``'s spaces, actor
    ``config.net_arch``; only its actor is fitted."""
    return PPO(
        "MultiInputPolicy",
        DummyVecEnv([lambda: single]),
        policy_kwargs={"net_arch": {"pi": list(config.net_arch), "vf": [64, 64]}},
        device="cpu",
        seed=seed,
    )


def score_row(policy: ActorCriticPolicy, scoring: gym.vector.VectorEnv) -> tuple[float, ...]:
    """The curve's scores of ``policy`` (``evaluate``): shares within 1 and 5 px, and
    the median final error (px)."""
    final = evaluate(policy, scoring)
    return (
        float(np.mean(final <= 1.0)),
        float(np.mean(final <= 5.0)),
        round(float(np.median(final)), 4),
    )


#: What a checkpoint of this trainer says it is (``checkpoint.json``'s ``trainer``).
TRAINER = "imitation"


def imitate(
    env_id: str,
    env_kwargs: dict[str, Any],
    out_dir: Path,
    config: DaggerConfig = DaggerConfig(),
    seed: int = 0,
    command: str | None = None,
    checkpoint_every: int = 1,
    max_wall_s: float | None = None,
) -> dict[str, Any]:
    """Run DAgger (module doc) on ``gymnasium.make(env_id, **env_kwargs)``'s tasks on one
    CPU thread and write the student (safe format), ``learning_curve.csv``/``.png`` and
    ``training.json`` into ``out_dir``; returns the training record. A checkpoint
    (``checkpoints``, ``imitation_state``) is written at iteration boundaries: before the
    first iteration, then after every ``checkpoint_every`` iterations, at the end, and
    where a SIGINT or SIGTERM or ``max_wall_s`` (s of wall time) stops the run;
    ``resume_imitation`` continues it."""
    run = {
        "algo": "bc" if config.beta_decay == 1 else "dagger",
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "seed": seed,
        "num_envs": config.arms,
        "config": asdict(config),
    }
    return _session(run, Path(out_dir), None, command, checkpoint_every, max_wall_s)


def resume_imitation(
    out_dir: Path,
    iterations: int | None = None,
    command: str | None = None,
    checkpoint_every: int = 1,
    max_wall_s: float | None = None,
) -> dict[str, Any]:
    """Continue the run whose checkpoint is in ``out_dir`` to its iterations (or to
    ``iterations``, when given) as ``imitate`` would have gone on: the same data, the
    same student. ValueError if ``out_dir`` holds no checkpoint of this trainer or the
    run has done that many iterations already."""
    checkpoint = read_checkpoint(out_dir)
    trainer = checkpoint.record.get("trainer")
    if trainer != TRAINER:
        raise ValueError(f"{out_dir} holds a checkpoint of {trainer!r}, not of a DAgger run")
    run = dict(checkpoint.record["run"])
    done = int(checkpoint.record["state"]["iterations_done"])
    target = run["config"]["iterations"] if iterations is None else iterations
    if target <= done:
        raise ValueError(
            f"the run in {out_dir} has done {done} iterations of {target}: give more "
            "iterations (--steps) to train on"
        )
    run["config"] = {**run["config"], "iterations": target}
    return _session(run, Path(out_dir), checkpoint, command, checkpoint_every, max_wall_s)


def _session(
    run: dict[str, Any],
    out_dir: Path,
    checkpoint: Checkpoint | None,
    command: str | None,
    checkpoint_every: int,
    max_wall_s: float | None,
) -> dict[str, Any]:
    """One session of a run: from its start, or from ``checkpoint``; then its files."""
    config = settings_from_json(DaggerConfig, run["config"], "DAgger", ("net_arch",))
    seed = int(run["seed"])
    env_id, env_kwargs = run["env_id"], run["env_kwargs"]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    out_dir.mkdir(parents=True, exist_ok=True)
    single = gym.make(env_id, **env_kwargs)
    experts = [make(config.expert, single) for _ in range(config.arms)]
    collecting = vector_env(
        env_id, collecting_kwargs(env_kwargs, experts[0]), config.arms, config.horizon
    )
    scoring = vector_env(env_id, env_kwargs, EVAL_TASKS, MAX_EPISODE_STEPS)
    model = student_model(single, config, seed)
    progress, saved_at, earlier = Progress(), None, []
    if checkpoint is not None:
        keys = list(collecting.single_observation_space.spaces)
        state, arrays = checkpoint.record["state"], checkpoint.arrays
        progress, rng = set_run_state(state, arrays, model.policy, generator, keys)
        saved_at, earlier = progress.iterations_done, list(checkpoint.record["sessions"])

    def save(session: BoundarySession) -> None:
        state, arrays = run_state(progress, model.policy, rng, generator)
        record = {
            "trainer": TRAINER,
            "run": run,
            "steps_done": progress.env_steps,
            "sessions": session.sessions(**_figures(progress)),
            "state": state,
            "versions": run_info.versions(),
        }
        write_checkpoint(out_dir, record, arrays, progress.iterations_done)
        session.saved(progress.iterations_done)

    try:
        with StopSignals() as signals:
            session = BoundarySession(checkpoint_every, max_wall_s, signals, saved_at, earlier)
            while True:
                ended = progress.iterations_done >= config.iterations
                stopping = not ended and session.stopping()
                if session.due(progress.iterations_done, stopping or ended):
                    save(session)
                if ended or stopping:
                    break
                _iterate(
                    progress, config, seed, collecting, experts, model, rng, generator, scoring
                )
            stopped_by = None if ended else session.stopped_by
        machine = run_info.machine()
    finally:
        torch.set_num_threads(threads)
    return _write_outputs(
        run, config, out_dir, model, progress, session, stopped_by, command, machine
    )


def _figures(progress: Progress) -> dict[str, int]:
    return {"iterations_at_end": progress.iterations_done, "steps_at_end": progress.env_steps}


def _iterate(
    progress: Progress,
    config: DaggerConfig,
    seed: int,
    collecting: gym.vector.VectorEnv,
    experts: list[Controller],
    model: PPO,
    rng: np.random.Generator,
    generator: torch.Generator,
    scoring: gym.vector.VectorEnv,
) -> None:
    """One iteration (module doc): collect, add to the data, refit, score; ``progress``
    updated."""
    iteration = progress.iterations_done
    beta = config.beta_decay**iteration
    student = model.policy if iteration > 0 else None
    batch, batch_labels, batch_errors, steps = collect(
        collecting, experts, student, beta, rng, seed * 1000 + iteration
    )
    fresh = fresh_losses(model.policy, batch, batch_labels, batch_errors, config.goal_px)
    progress.env_steps += steps
    progress.data = {
        key: np.concatenate([progress.data[key], value]) if progress.data else value
        for key, value in batch.items()
    }
    progress.labels = (
        np.concatenate([progress.labels, batch_labels]) if len(progress.labels) else batch_labels
    )
    progress.errors_px = np.concatenate([progress.errors_px, batch_errors])
    labelled = len(progress.labels)
    refit = replace(config, gradient_steps=config.refit_steps(labelled))
    weights = config.weights(progress.errors_px)
    loss = fit(model.policy, progress.data, progress.labels, refit, generator, weights)
    scores = score_row(model.policy, scoring)
    progress.rows.append((progress.env_steps, labelled, round(beta, 6), *scores, *fresh))
    progress.iterations_done += 1
    print(f"iteration {iteration}: {progress.rows[-1]}, loss {loss:.3g}", flush=True)


def _write_outputs(
    run: dict[str, Any],
    config: DaggerConfig,
    out_dir: Path,
    model: PPO,
    progress: Progress,
    session: BoundarySession,
    stopped_by: str | None,
    command: str | None,
    machine: dict[str, Any],
) -> dict[str, Any]:
    """The student (safe format), the learning curve and training.json, as far as the
    run got."""
    algo, env_id, env_kwargs, rows = run["algo"], run["env_id"], run["env_kwargs"], progress.rows
    save_policy(model, None, out_dir)
    write_bytes_atomic(out_dir / "learning_curve.csv", curve_csv(CURVE_COLUMNS, rows))
    title = f"{algo} from {config.expert}: {env_id} {env_kwargs}"
    write_bytes_atomic(out_dir / "learning_curve.png", curve_png(rows, title))
    sessions = session.sessions(**_figures(progress))
    record = {
        "algo": algo,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "seed": run["seed"],
        "config": asdict(config),
        "env_steps": progress.env_steps,
        "iterations_done": progress.iterations_done,
        "labelled_states": len(progress.labels),
        "wall_s": round(sum(s["wall_s"] for s in sessions), 2),
        "sessions": sessions,
        "max_wall_s": session.max_wall_s,
        "stopped_by_wall_clock": session.reached_wall_clock,
        "stopped_by_signal": stopped_by,
        "final_eval": dict(zip(CURVE_COLUMNS, rows[-1], strict=True)) if rows else None,
        "eval_seed": EVAL_SEED,
        "command": command,
        "versions": run_info.versions(),
        "machine": machine,
    }
    write_bytes_atomic(out_dir / "training.json", (json.dumps(record, indent=2) + "\n").encode())
    return record
