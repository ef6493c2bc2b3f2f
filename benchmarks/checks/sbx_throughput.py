"""Env steps per second of SAC-family training on the native vector env, measured side by
side in one process: stable-baselines3's SAC (torch) against sbx's SAC, TQC and CrossQ
(JAX), each with its hyperparameter table (``[sac]``, ``[sbx-*]``: 64x64 networks, batch
256, HER, VecNormalize), on the same number of arms at the same update-to-data ratio
(gradient steps per env step), and the vector env alone under random actions (the
collection limit). Each model is built and warmed up once (learning started, JAX's
functions compiled), then timed for ``--steps`` env steps a round, the rounds
interleaved so that load on the machine hits every case alike; figures are medians over
the rounds, with the 1-minute load average beside each.

``python -m pkm_gym.benchmarks.checks.sbx_throughput [--arms 16] [--utd 1] [--steps 4096]
[--rounds 2] [--jax-threads N]``. Needs the rl and sbx extras. ``--jax-threads 1`` runs
XLA's CPU client on one thread (``XLA_FLAGS``, set before JAX is imported); by default
it uses every core. Torch runs on one thread, as ``pkm-gym train`` runs it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Any

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
#: The 3-joint PUMA eye-to-hand task the RL baselines train on (docs/learned.md).
ENV_KWARGS = {
    "n_joints": 3,
    "start_within_rad": 1.0,
    "reward": "log",
    "terminate_on_success": False,
}
#: The replay buffer of each model here, transitions: smaller than the tables' 1e6 so that
#: four models fit beside each other; sampling costs the same in any buffer this size.
BUFFER = 200_000
CASES = ("sb3-sac", "sbx-sac", "sbx-tqc", "sbx-crossq")


def _jax_flags(threads: int | None) -> None:
    """XLA's CPU client on ``threads`` threads (None: its default, every core)."""
    if threads is not None:
        os.environ["XLA_FLAGS"] = (
            f"--xla_cpu_multi_thread_eigen={'true' if threads > 1 else 'false'} "
            f"intra_op_parallelism_threads={threads}"
        )


class _TimedTrain:
    """Wraps a model's ``train`` to add up the seconds spent in gradient updates."""

    def __init__(self, model: Any) -> None:
        self.seconds, self._train = 0.0, model.train
        model.train = self

    def __call__(self, *args: Any, **kwargs: Any) -> None:
        start = time.perf_counter()
        self._train(*args, **kwargs)
        self.seconds += time.perf_counter() - start


def _model(case: str, arms: int, utd: float, seed: int) -> Any:
    """The model of ``case`` on ``arms`` arms at ``utd`` gradient steps per env step."""
    from pkm_gym.controllers.learning import hyperparameters, sb3_session, sbx_training

    if case == "sb3-sac":
        hp = hyperparameters.hyperparameters("sac")
    else:
        hp = sbx_training.sbx_hyperparameters(case)
    hp = {**hp, "buffer_size": BUFFER, "train_freq": 1, "gradient_steps": round(utd * arms)}
    hp = sbx_training.effective_hyperparameters(hp, ENV_ID, ENV_KWARGS, arms)
    venv = sb3_session.build_env(ENV_ID, ENV_KWARGS, hp, arms)
    if case == "sb3-sac":
        return sb3_session.build_model("sac", hp, venv, seed)
    return sbx_training.build_sbx_model(case, hp, venv, seed)


def _env_only(arms: int, steps: int, seed: int) -> float:
    """Env steps/s of the SB3 view of the vector env under random actions."""
    import numpy as np

    from pkm_gym.envs.vector.sb3_vector import make_sb3_vector_env

    venv = make_sb3_vector_env(ENV_ID, arms, **ENV_KWARGS)
    venv.seed(seed)
    venv.reset()
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (steps // arms, arms, venv.action_space.shape[0]))
    start = time.perf_counter()
    for action in actions:
        venv.step(action.astype(np.float32))
    seconds = time.perf_counter() - start
    venv.close()
    return len(actions) * arms / seconds


def measure(
    cases: tuple[str, ...], arms: int, utd: float, steps: int, rounds: int, seed: int = 0
) -> list[dict[str, Any]]:
    """One row per case: env steps/s, gradient steps/s, the share of time in updates
        (medians over ``rounds``), env steps per CPU second of this process (every thread's
    time: what the figure would be on a core of its own) and the load averages seen."""
    import torch

    torch.set_num_threads(1)
    models, timers, results = {}, {}, {case: [] for case in cases}
    for case in cases:
        model = _model(case, arms, utd, seed)
        warm = model.learning_starts + 8 * arms  # learning started, functions compiled
        model.learn(total_timesteps=warm)
        models[case], timers[case] = model, _TimedTrain(model)
    for _ in range(rounds):
        for case in cases:
            model, timer = models[case], timers[case]
            load, steps_before = os.getloadavg()[0], model.num_timesteps
            updates_before, grads_before = timer.seconds, model._n_updates
            start, cpu = time.perf_counter(), time.process_time()
            model.learn(total_timesteps=steps, reset_num_timesteps=False)
            seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
            done = model.num_timesteps - steps_before
            results[case].append(
                {
                    "env_steps_s": done / seconds,
                    "env_steps_cpu_s": done / cpu,
                    "grad_steps_s": (model._n_updates - grads_before) / seconds,
                    "update_share": (timer.seconds - updates_before) / seconds,
                    "load": (load, os.getloadavg()[0]),
                }
            )
        load, cpu = os.getloadavg()[0], time.process_time()
        rate = _env_only(arms, steps, seed)
        cpu = time.process_time() - cpu
        results.setdefault("env-only", []).append(
            {
                "env_steps_s": rate,
                "env_steps_cpu_s": steps // arms * arms / cpu,
                "load": (load, os.getloadavg()[0]),
            }
        )
    rows = []
    for case, runs in results.items():
        row = {"case": case, "runs": len(runs)}
        for key in ("env_steps_s", "env_steps_cpu_s", "grad_steps_s", "update_share"):
            if key in runs[0]:
                row[key] = statistics.median(run[key] for run in runs)
        row["load"] = (min(r["load"][0] for r in runs), max(r["load"][1] for r in runs))
        rows.append(row)
    for model in models.values():
        model.get_env().close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--arms", type=int, default=16, help="arms of the vector env")
    parser.add_argument("--utd", type=float, default=1.0, help="gradient steps per env step")
    parser.add_argument("--steps", type=int, default=4096, help="timed env steps a round")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds")
    parser.add_argument("--jax-threads", type=int, default=None, help="XLA CPU threads")
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    args = parser.parse_args()
    _jax_flags(args.jax_threads)
    import jax

    rows = measure(tuple(args.cases), args.arms, args.utd, args.steps, args.rounds)
    base = next((row["env_steps_s"] for row in rows if row["case"] == "sb3-sac"), None)
    print(
        f"{ENV_ID} {ENV_KWARGS}: {args.arms} arms, {round(args.utd * args.arms)} gradient "
        f"steps per vector step (UTD {args.utd:g}), batch 256, {args.steps} timed env steps "
        f"x {args.rounds} rounds; {os.cpu_count()} CPUs; torch 1 thread; JAX {jax.__version__} "
        f"on {jax.devices()}, XLA_FLAGS={os.environ.get('XLA_FLAGS', '(default: every core)')}"
    )
    print(f"{'case':<11} {'env steps/s':>11} {'per CPU s':>9} {'grad steps/s':>12} "
          f"{'in updates':>10} {'vs sb3-sac':>10}  load avg (1 min)")  # fmt: skip
    for row in rows:
        grads = f"{row['grad_steps_s']:12.0f}" if "grad_steps_s" in row else " " * 12
        share = f"{row['update_share']:10.0%}" if "update_share" in row else " " * 10
        ratio = f"{row['env_steps_s'] / base:9.2f}x" if base else " " * 10
        low, high = row["load"]
        print(
            f"{row['case']:<11} {row['env_steps_s']:11.0f} {row['env_steps_cpu_s']:9.0f} "
            f"{grads} {share} {ratio}  "
            f"{low:.2f}-{high:.2f}"
        )


if __name__ == "__main__":
    main()
