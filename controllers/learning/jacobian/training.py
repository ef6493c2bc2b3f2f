"""Teach a ``JacobianNet`` off line from logged motion, calibration-free.

Data: random joint moves of many arms of the native vector env (actions uniform in
[-1, 1], so each joint moves up to ``max_step`` rad a step), logging only what a real
arm and camera give: the joint angles q (rad, the encoders) before and after each move
and the image features s (px) of the tracked points. No camera model, no kinematics.

Loss: each logged move is a finite difference of the perceptual kinematic map. At the
midpoint of a move, J((q0 + q1) / 2) (q1 - q0) equals s1 - s0 up to third order in the
move, so the network is fitted to minimise the mean squared pixel residual
|J(q_mid) dq - ds|^2 over the points seen at both ends.

Check: the fitted J is compared with the exact Jacobian of the simulator
(``Sensor.jacobian``) at configurations drawn from a stream of their own; that
comparison is analysis only and never feeds the fit.

Seeds: every task the trainer draws comes from vector-env resets seeded by
``training_seeds(seed)``: 64-bit integers from ``numpy.random.SeedSequence`` under the
key ``TRAINING_KEY``, recorded in ``training.json``, so they can be checked against the
evaluation suites' seeds (disjoint task streams).

The parts: ``jacobian_data`` (the moves and the check), ``jacobian_fit`` (the network
and its fit), ``jacobian_outputs`` (the files); a session of a run is here.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from ...jacobian_net import JacobianNet
from ..state.boundary_session import BoundarySession
from ..state.checkpoints import (
    Checkpoint,
    StopSignals,
    read_checkpoint,
    settings_from_json,
    write_checkpoint,
)
from ..state.jacobian_state import data_digest
from .data import (
    TRAINING_KEY,
    Moves,
    check_configurations,
    collect_moves,
    exact_jacobians,
    relative_errors,
    training_seeds,
)
from .fit import Fitting, JacobianConfig, fit_epoch, fit_tensors, to_numpy
from .outputs import CURVE_COLUMNS, versions, write_outputs

__all__ = [
    "CURVE_COLUMNS",
    "TRAINER",
    "TRAINING_KEY",
    "JacobianConfig",
    "collect_moves",
    "exact_jacobians",
    "relative_errors",
    "resume_jacobian",
    "teach_jacobian",
    "training_seeds",
]


#: What a checkpoint of this trainer says it is (``checkpoint.json``'s ``trainer``).
TRAINER = "jacobian"


def teach_jacobian(
    env_id: str,
    env_kwargs: dict[str, Any],
    out_dir: Path,
    config: JacobianConfig = JacobianConfig(),  # noqa: B008  (frozen: one shared default is safe)
    seed: int = 0,
    command: str | None = None,
    progress: bool = True,
    checkpoint_every: int = 1,
    max_wall_s: float | None = None,
) -> dict[str, Any]:
    """Collect moves and fit a ``JacobianNet`` (module doc) on one CPU thread; write the
    model, ``learning_curve.csv``/``.png`` and ``training.json`` into ``out_dir`` and
    return the training record. A checkpoint (``checkpoints``, ``jacobian_state``) is
    written at epoch boundaries: before the first epoch, then after every
    ``checkpoint_every`` epochs, at the end, and where a SIGINT or SIGTERM or
    ``max_wall_s`` (s of wall time) stops the run; ``resume_jacobian`` continues it."""
    run = {
        "algo": "jacobian",
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "seed": seed,
        "num_envs": config.arms,
        "config": asdict(config),
    }
    return _session(run, Path(out_dir), None, command, progress, checkpoint_every, max_wall_s)


def resume_jacobian(
    out_dir: Path,
    command: str | None = None,
    progress: bool = True,
    checkpoint_every: int = 1,
    max_wall_s: float | None = None,
) -> dict[str, Any]:
    """Continue the run whose checkpoint is in ``out_dir`` to its last epoch as
    ``teach_jacobian`` would have gone on, on the moves collected again (refused unless
    they are the run's bit for bit). ValueError if ``out_dir`` holds no checkpoint of
    this trainer or the run is complete (its epochs are fixed by its LR schedule)."""
    checkpoint = read_checkpoint(out_dir)
    trainer = checkpoint.record.get("trainer")
    if trainer != TRAINER:
        raise ValueError(f"{out_dir} holds a checkpoint of {trainer!r}, not of a Jacobian run")
    run = checkpoint.record["run"]
    done, epochs = int(checkpoint.record["state"]["epochs_done"]), run["config"]["epochs"]
    if done >= epochs:
        raise ValueError(f"the run in {out_dir} is complete: {done} epochs of {epochs}")
    return _session(run, Path(out_dir), checkpoint, command, progress, checkpoint_every, max_wall_s)


def _session(
    run: dict[str, Any],
    out_dir: Path,
    checkpoint: Checkpoint | None,
    command: str | None,
    progress: bool,
    checkpoint_every: int,
    max_wall_s: float | None,
) -> dict[str, Any]:
    """One session of a run: collect, then fit from the start or from ``checkpoint``;
    then its files."""
    config = settings_from_json(JacobianConfig, run["config"], "learned-Jacobian", ("hidden",))
    seed = int(run["seed"])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(np.random.SeedSequence([TRAINING_KEY, seed, 1]))
    out_dir.mkdir(parents=True, exist_ok=True)
    vector = _vector(run["env_id"], run["env_kwargs"], config.arms)
    env = vector.unwrapped
    resets = -(-config.moves // (config.arms * env.max_episode_steps))
    seeds = training_seeds(seed, resets)
    saved_at, earlier = None, []
    if checkpoint is not None:
        saved_at = int(checkpoint.record["state"]["epochs_done"])
        earlier = list(checkpoint.record["sessions"])
    try:
        with StopSignals() as signals:
            session = BoundarySession(checkpoint_every, max_wall_s, signals, saved_at, earlier)
            moves, check = _collect(vector, config, seeds, seed, rng)
            collect_s = session.wall_s()
            template = _template(env, check)
            parts = [moves.q0, moves.q1, moves.s0, moves.s1, moves.seen, *check]
            digest = data_digest(parts, template.scale_px_per_rad)
            fitting = Fitting(template, config, len(moves.q0), generator)
            if checkpoint is not None:
                fitting.restore(checkpoint.record["state"], checkpoint.arrays, digest)
            tensors = fit_tensors(moves, template)
            fit_start = time.perf_counter()

            def save() -> None:
                fit_s = fitting.seconds_before + time.perf_counter() - fit_start
                state, arrays = fitting.state(fit_s, digest)
                record = {
                    "trainer": TRAINER,
                    "run": run,
                    "steps_done": int(len(moves.q0)),
                    "sessions": session.sessions(**_figures(fitting, collect_s)),
                    "state": state,
                    "versions": versions(),
                }
                write_checkpoint(out_dir, record, arrays, len(fitting.rows))
                session.saved(len(fitting.rows))

            while True:
                ended = len(fitting.rows) >= config.epochs
                stopping = not ended and session.stopping()
                if session.due(len(fitting.rows), stopping or ended):
                    save()
                if ended or stopping:
                    break
                row = fit_epoch(fitting, tensors, template, config, check, fit_start)
                if progress:
                    print(dict(zip(CURVE_COLUMNS, row, strict=True)), flush=True)
            stopped_by = None if ended else session.stopped_by
    finally:
        torch.set_num_threads(threads)
    net = to_numpy(fitting.network, template)
    return write_outputs(
        run, config, out_dir, net, fitting.rows, seeds, session, collect_s, stopped_by, command
    )


def _vector(env_id: str, env_kwargs: dict[str, Any], arms: int) -> gym.vector.VectorEnv:
    """``arms`` arms of the native vector env of ``env_id``, not ending at success."""
    return gym.make_vec(
        env_id,
        num_envs=arms,
        vectorization_mode="vector_entry_point",
        **{**env_kwargs, "terminate_on_success": False},
    )


def _collect(
    vector: gym.vector.VectorEnv,
    config: JacobianConfig,
    seeds: list[int],
    seed: int,
    rng: np.random.Generator,
) -> tuple[Moves, tuple[np.ndarray, np.ndarray]]:
    """The run's moves, and its check: configurations (M, n) rad of the check stream and
    their exact Jacobians (M, 2k, n) px/rad."""
    n = vector.unwrapped.n_joints
    moves = collect_moves(vector, config.moves, seeds, rng)
    check_q = check_configurations(vector, config.check_configurations, seed)
    return moves, (check_q[:, :n], exact_jacobians(vector, check_q))


def _template(env: Any, check: tuple[np.ndarray, np.ndarray]) -> JacobianNet:
    """The frame of the net to fit, weights aside: the controlled joints' ranges (rad),
    the tracked points, and the output scale, the typical |J| entry of ``check``."""
    n, k = env.n_joints, env.sensor.points.count
    q_low, q_high = np.array(env.task.q_low)[:n], np.array(env.task.q_high)[:n]
    scale = float(np.sqrt(np.mean(check[1] ** 2)))  # typical |J| entry, px/rad
    return JacobianNet((), (), q_low, q_high, k, round(scale, 3))


def _figures(fitting: Fitting, collect_s: float) -> dict[str, Any]:
    """What a session adds to its entry in the record: the epochs done at its end and its
    seconds of collecting."""
    return {"epochs_at_end": len(fitting.rows), "collect_s": round(collect_s, 2)}
