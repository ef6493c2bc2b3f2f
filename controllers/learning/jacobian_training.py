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
"""

from __future__ import annotations

import io
import json
import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from pkm_gym.atomic_files import write_bytes_atomic, write_text_atomic

from ..jacobian_net import TRAINING_FILE, JacobianNet
from .learning_curves import curve_csv
from .state.boundary_session import BoundarySession
from .state.checkpoints import (
    Checkpoint,
    StopSignals,
    read_checkpoint,
    settings_from_json,
    write_checkpoint,
)
from .state.jacobian_state import data_digest, run_state, set_run_state

#: SeedSequence keys of the trainer's task streams: data, and the exact-Jacobian check.
TRAINING_KEY, CHECK_KEY = 0x4A4E4554, 0x4A434B  # "JNET", "JCK"
CURVE_COLUMNS = ("epoch", "seconds", "train_rms_px", "check_rel_median", "check_rel_p90")


@dataclass(frozen=True)
class JacobianConfig:
    """Data and fitting budget. ``moves``: logged moves in all; ``arms``: vector-env arms
    moving together; ``hidden``: layer widths; Adam at ``learning_rate``, cosine-decayed
    to zero over ``epochs`` passes of minibatches of ``batch_size`` moves."""

    moves: int = 2_000_000
    arms: int = 1024
    hidden: tuple[int, ...] = (256, 256, 256)
    epochs: int = 15
    # Small minibatches: the fit is limited by gradient steps, not data (6 joints, 500k
    # moves, 10 epochs: batch 4096 stalled at 18 % median error against the exact
    # Jacobian, batch 512 reached 5.5 %; docs/learned.md).
    batch_size: int = 512
    learning_rate: float = 1e-3
    check_configurations: int = 2000


def training_seeds(seed: int, count: int) -> list[int]:
    """The vector-env reset seeds of training run ``seed``: 64-bit integers from its own
    SeedSequence stream (``TRAINING_KEY``), never a small evaluation seed in practice
    (the chance that one is below 2**32 is 2**-32 each)."""
    state = np.random.SeedSequence([TRAINING_KEY, seed]).generate_state(count, np.uint64)
    return [int(value) for value in state]


@dataclass(frozen=True)
class Moves:
    """Logged moves: joint angles before and after (M, n) rad, features before and after
    (M, 2k) px, and which feature coordinates were seen at both ends (M, 2k)."""

    q0: np.ndarray
    q1: np.ndarray
    s0: np.ndarray
    s1: np.ndarray
    seen: np.ndarray


def collect_moves(
    vector: gym.vector.VectorEnv, count: int, seeds: list[int], rng: np.random.Generator
) -> Moves:
    """``count`` random moves of the arms of ``vector`` (a ``PKMVectorEnv``, next-step
    autoreset): episodes restart from a reset seeded by the next of ``seeds`` whenever
    that many steps pass, and every transition into an autoreset is dropped."""
    env = vector.unwrapped
    n, num = env.n_joints, env.num_envs
    q0s, q1s, s0s, s1s, seens = [], [], [], [], []
    kept, seed_index = 0, 0
    steps_per_reset = env.max_episode_steps
    while kept < count:
        if seed_index >= len(seeds):
            raise ValueError("not enough seeds for the moves asked for")
        obs, info = vector.reset(seed=seeds[seed_index])
        seed_index += 1
        q, s = env.q[:, :n].copy(), info["features_px"].reshape(num, -1).copy()
        visible = _seen(info)
        resetting = np.zeros(num, dtype=bool)
        for _ in range(steps_per_reset):
            actions = rng.uniform(-1.0, 1.0, (num, n))
            obs, _, terminated, truncated, info = vector.step(actions)
            q_next = env.q[:, :n].copy()
            s_next = info["features_px"].reshape(num, -1).copy()
            visible_next = _seen(info)
            good = ~resetting
            q0s.append(q[good])
            q1s.append(q_next[good])
            s0s.append(s[good])
            s1s.append(s_next[good])
            seens.append((visible & visible_next)[good])
            kept += int(good.sum())
            q, s, visible = q_next, s_next, visible_next
            resetting = terminated | truncated
            if kept >= count:
                break
    return Moves(*(np.concatenate(part)[:count] for part in (q0s, q1s, s0s, s1s, seens)))


def _seen(info: dict[str, Any]) -> np.ndarray:
    """Per feature coordinate (M, 2k): the env saw the point (in front of the camera and
    inside the image: not ``info["hidden"]``)."""
    return np.repeat(~np.asarray(info["hidden"], dtype=bool), 2, axis=1)


def check_configurations(vector: gym.vector.VectorEnv, count: int, seed: int) -> np.ndarray:
    """``count`` task configurations (starts and goals, rad, all joints) from the check
    stream (``CHECK_KEY``), disjoint from the training stream."""
    env = vector.unwrapped
    q = []
    state = np.random.SeedSequence([CHECK_KEY, seed]).generate_state(count, np.uint64)
    for value in state:
        vector.reset(seed=int(value))
        q.extend([env.q_start.copy(), env.q_goal.copy()])
        if sum(len(batch) for batch in q) >= count:
            break
    return np.concatenate(q)[:count]


def exact_jacobians(vector: gym.vector.VectorEnv, q: np.ndarray) -> np.ndarray:
    """The simulator's exact Jacobians (M, 2k, n) px/rad at ``q`` (M, 6) rad: analysis."""
    env = vector.unwrapped
    n = env.n_joints
    return np.stack([env.sensor.jacobian(row, env._data)[:, :n] for row in q])


def relative_errors(estimate: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """|J_hat - J|_F / |J|_F per configuration."""
    difference = np.linalg.norm(estimate - exact, axis=(1, 2))
    return difference / np.linalg.norm(exact, axis=(1, 2))


class _Network(torch.nn.Module):
    def __init__(self, n_inputs: int, n_outputs: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        sizes = [n_inputs, *hidden]
        layers: list[torch.nn.Module] = []
        for a, b in zip(sizes[:-1], sizes[1:], strict=True):
            layers += [torch.nn.Linear(a, b), torch.nn.Tanh()]
        layers.append(torch.nn.Linear(sizes[-1], n_outputs))
        self.layers = torch.nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


def _to_numpy(network: _Network, template: JacobianNet) -> JacobianNet:
    linears = [m for m in network.layers if isinstance(m, torch.nn.Linear)]
    return JacobianNet(
        tuple(m.weight.detach().double().numpy().T.copy() for m in linears),
        tuple(m.bias.detach().double().numpy().copy() for m in linears),
        template.q_low,
        template.q_high,
        template.n_points,
        template.scale_px_per_rad,
    )


class Fitting:
    """A fit (module doc) under way: the network, Adam at ``config.learning_rate``, its
    cosine schedule to zero over every minibatch of ``config.epochs`` epochs, the
    generator of each epoch's minibatch order, and the learning-curve rows so far."""

    def __init__(
        self, template: JacobianNet, config: JacobianConfig, moves: int, generator: torch.Generator
    ) -> None:
        n, k = template.n_joints, template.n_points
        self.network = _Network(3 * n, 2 * k * n, config.hidden)
        self.optimiser = torch.optim.Adam(self.network.parameters(), lr=config.learning_rate)
        self.batches = max(1, moves // config.batch_size)
        self.schedule = torch.optim.lr_scheduler.CosineAnnealingLR(
            self.optimiser, config.epochs * self.batches
        )
        self.generator = generator
        self.rows: list[tuple] = []
        #: Seconds of fitting in the sessions before this one.
        self.seconds_before = 0.0


def fit_tensors(moves: Moves, template: JacobianNet) -> list[torch.Tensor]:
    """The fit's inputs as float32 tensors: the network's input at each move's midpoint,
    the joint move dq (rad), the feature move ds (px) and the seen mask."""
    midpoint = template.inputs((moves.q0 + moves.q1) / 2.0)
    arrays = (midpoint, moves.q1 - moves.q0, moves.s1 - moves.s0, moves.seen)
    return [torch.from_numpy(a.astype(np.float32)) for a in arrays]


def fit_epoch(
    fitting: Fitting,
    tensors: list[torch.Tensor],
    template: JacobianNet,
    config: JacobianConfig,
    check: tuple[np.ndarray, np.ndarray],
    started: float,
) -> tuple:
    """One epoch of minibatches in a fresh random order; returns its learning-curve row
    (also appended to ``fitting.rows``): epoch, seconds of fitting at its end (this
    session's since ``started``, a ``time.perf_counter`` reading, and those before), the RMS
    pixel residual of its moves, and the median and 90th percentile relative error
    against the exact Jacobians ``check`` (q (M, n), J)."""
    n, k = template.n_joints, template.n_points
    network, optimiser = fitting.network, fitting.optimiser
    scale = template.scale_px_per_rad
    order = torch.randperm(len(tensors[0]), generator=fitting.generator)
    total, weight = 0.0, 0.0
    for index in range(fitting.batches):
        chosen = order[index * config.batch_size : (index + 1) * config.batch_size]
        x, dq, ds, seen = (t[chosen] for t in tensors)
        jacobian = network(x).reshape(-1, 2 * k, n) * scale
        residual = (torch.bmm(jacobian, dq[:, :, None])[:, :, 0] - ds) * seen
        loss = (residual**2).sum() / seen.sum().clamp(min=1.0)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        fitting.schedule.step()
        total += float(loss.detach()) * float(seen.sum())
        weight += float(seen.sum())
    errors = relative_errors(_to_numpy(network, template)(check[0]), check[1])
    row = (
        len(fitting.rows) + 1,
        round(fitting.seconds_before + time.perf_counter() - started, 2),
        round(float(np.sqrt(total / max(weight, 1.0))), 5),
        round(float(np.median(errors)), 5),
        round(float(np.percentile(errors, 90)), 5),
    )
    fitting.rows.append(row)
    return row


#: What a checkpoint of this trainer says it is (``checkpoint.json``'s ``trainer``).
TRAINER = "jacobian"


def teach_jacobian(
    env_id: str,
    env_kwargs: dict[str, Any],
    out_dir: Path,
    config: JacobianConfig = JacobianConfig(),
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
    env_id, env_kwargs = run["env_id"], run["env_kwargs"]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(np.random.SeedSequence([TRAINING_KEY, seed, 1]))
    out_dir.mkdir(parents=True, exist_ok=True)
    vector = gym.make_vec(
        env_id,
        num_envs=config.arms,
        vectorization_mode="vector_entry_point",
        **{**env_kwargs, "terminate_on_success": False},
    )
    env = vector.unwrapped
    n, k = env.n_joints, env.sensor.points.count
    resets = -(-config.moves // (config.arms * env.max_episode_steps))
    seeds = training_seeds(seed, resets)
    saved_at, earlier = None, []
    if checkpoint is not None:
        saved_at = int(checkpoint.record["state"]["epochs_done"])
        earlier = list(checkpoint.record["sessions"])
    try:
        with StopSignals() as signals:
            session = BoundarySession(checkpoint_every, max_wall_s, signals, saved_at, earlier)
            moves = collect_moves(vector, config.moves, seeds, rng)
            check_q = check_configurations(vector, config.check_configurations, seed)
            check = (check_q[:, :n], exact_jacobians(vector, check_q))
            collect_s = session.wall_s()
            q_low, q_high = np.array(env.task.q_low)[:n], np.array(env.task.q_high)[:n]
            scale = float(np.sqrt(np.mean(check[1] ** 2)))  # typical |J| entry, px/rad
            template = JacobianNet((), (), q_low, q_high, k, round(scale, 3))
            parts = [moves.q0, moves.q1, moves.s0, moves.s1, moves.seen, *check]
            digest = data_digest(parts, template.scale_px_per_rad)
            fitting = Fitting(template, config, len(moves.q0), generator)
            if checkpoint is not None:
                state, arrays = checkpoint.record["state"], checkpoint.arrays
                fitting.rows = set_run_state(
                    state,
                    arrays,
                    fitting.network,
                    fitting.optimiser,
                    fitting.schedule,
                    generator,
                    digest,
                )
                fitting.seconds_before = float(state["fit_s"])
            tensors = fit_tensors(moves, template)
            fit_start = time.perf_counter()

            def save() -> None:
                fit_s = fitting.seconds_before + time.perf_counter() - fit_start
                state, arrays = run_state(
                    fitting.network,
                    fitting.optimiser,
                    fitting.schedule,
                    generator,
                    fitting.rows,
                    fit_s,
                    digest,
                )
                record = {
                    "trainer": TRAINER,
                    "run": run,
                    "steps_done": int(len(moves.q0)),
                    "sessions": session.sessions(**_figures(fitting, collect_s)),
                    "state": state,
                    "versions": _versions(),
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
    net = _to_numpy(fitting.network, template)
    return _write_outputs(
        run, config, out_dir, net, fitting.rows, seeds, session, collect_s, stopped_by, command
    )


def _figures(fitting: Fitting, collect_s: float) -> dict[str, Any]:
    return {"epochs_at_end": len(fitting.rows), "collect_s": round(collect_s, 2)}


def _versions() -> dict[str, str]:
    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
    }


def _write_outputs(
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
        "versions": _versions(),
        "machine": {"machine": platform.machine(), "torch_threads": 1},
    }
    text = json.dumps(record, indent=2) + "\n"
    write_text_atomic(out_dir / TRAINING_FILE, text)
    return json.loads(text)


def _curve_png(rows: list[tuple], title: str) -> bytes:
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
