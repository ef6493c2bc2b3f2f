"""Reinforcement learning at real budgets, as a queue of resumable runs: a sweep of
SAC-family configurations on the 3-joint PUMA eye-to-hand task at a fixed budget, each
scored on validation tasks; then the sweep's best configuration and PPO at 2M env steps
on 3 training seeds (3 and 6 joints eye-to-hand) and on one seed (6 joints eye-in-hand).

``python -m pkm_gym.benchmarks.learning.rl_budget --out DIR [--stage sweep|budget|all]`` runs
what the queue still lacks, one run at a time, through ``pkm-gym train`` (checkpointed
every ``CHECKPOINT_EVERY`` env steps; a run found stopped is resumed with ``--resume``)
and ``pkm-gym bench`` (resumed likewise). Killed at any moment, the same command goes on
where it stopped, so budgets of hours are reached over several sessions. Each finished
row is appended to ``DIR/sweep.md`` / ``DIR/budget.md`` (and ``.csv``) as it lands.

Validation tasks are single-env seeds ``VALIDATION_SEEDS`` of the evaluation stream
(from ``training_env.EVALUATION_SEEDS_FROM``): disjoint from every trainer's tasks and
from the held-out evaluation set (``heldout`` suite, seeds 1,000,000-1,000,099). The
score is holding: every episode runs its 200 steps (``terminate_on_success = false``)
and is scored by its final RMS pixel error.
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.statistics import wilson_interval
from ..records import final_px, read_records

EYE_TO_HAND, EYE_IN_HAND = "pkm_gym/Puma560EyeToHand-v0", "pkm_gym/Puma560EyeInHand-v0"
#: Every run: starts within 1 rad of the goal in each joint, holds for 200 steps.
BASE_KWARGS = {"start_within_rad": 1.0, "terminate_on_success": False}
ARMS = 32  # arms of the native vector env per run
SWEEP_STEPS = 300_000  # env steps of each sweep configuration
BUDGET_STEPS = 2_000_000  # env steps of each budget run
CHECKPOINT_EVERY = 50_000
VALIDATION_SEEDS = "1500000-1500049"
THRESHOLDS_PX = (1.0, 2.0, 5.0, 10.0)


@dataclass(frozen=True)
class Config:
    """One training configuration: the algorithm, the env's reward, the update-to-data
    ratio (None: PPO) and hyperparameters replacing the table's."""

    name: str
    algo: str
    reward: str
    utd: float | None
    hp: dict[str, Any] = field(default_factory=dict)
    #: PPO takes the error as an observation; HER's relabelled goals would make it stale.
    error_obs: bool = False

    def env_kwargs(self, n_joints: int, env_id: str = EYE_TO_HAND) -> dict[str, Any]:
        kwargs = {"n_joints": n_joints, **BASE_KWARGS, "reward": self.reward}
        # Eye-to-hand runs keep failure_reward=0, as the sweep ran (their episodes almost
        # never fail: 9,984 episodes in the 3-joint seed 0's 2M steps); eye-in-hand runs
        # are charged the default, without which PPO learned to lose the landmarks.
        if env_id == EYE_TO_HAND:
            kwargs["failure_reward"] = 0.0
        return kwargs | ({"error_obs": True} if self.error_obs else {})

    def hyperparameters(self, env_id: str) -> dict[str, Any]:
        """``hp``; eye-to-hand, where no failure is charged, without HER's copies of the
        info (the table copies them so that relabelled rewards charge failures)."""
        if env_id != EYE_TO_HAND or self.utd is None:
            return self.hp
        return {**self.hp, "replay_buffer_kwargs": {"copy_info_dict": False}}


WIDE = {"policy_kwargs": {"net_arch": [256, 256]}}
#: The sweep: sbx's SAC with the three rewards, TQC and CrossQ, two update-to-data
#: ratios and two network sizes; everything else as ``rl_hyperparams.toml``.
SWEEP = (
    Config("sac-dense", "sbx-sac", "dense", 0.125),
    Config("sac-sparse", "sbx-sac", "sparse", 0.125),
    Config("sac-log", "sbx-sac", "log", 0.125),
    Config("sac-log-utd0.25", "sbx-sac", "log", 0.25),
    Config("sac-log-256", "sbx-sac", "log", 0.125, WIDE),
    Config("tqc-log", "sbx-tqc", "log", 0.125),
    Config("crossq-log", "sbx-crossq", "log", 0.125),
    Config("crossq-log-256", "sbx-crossq", "log", 0.125, WIDE),
)
#: PPO as the shipped PPO 2M runs were trained (docs/learned.md).
PPO = Config("ppo-log", "ppo", "log", None, error_obs=True)


#: The pkm-gym command of this Python (the entry point installed beside it).
PKM_GYM = str(Path(sys.executable).with_name("pkm-gym"))


def _train_command(config: Config, env_id: str, n_joints: int, steps: int, seed: int, out: Path):
    argv = [PKM_GYM, "train", "--algo", config.algo, "--env", env_id]
    argv += ["--env-kwargs", json.dumps(config.env_kwargs(n_joints, env_id))]
    argv += ["--steps", str(steps), "--num-envs", str(ARMS), "--seed", str(seed)]
    if config.utd is not None:
        argv += ["--utd", str(config.utd)]
    hp = config.hyperparameters(env_id)
    if hp:
        argv += ["--hp", json.dumps(hp)]
    return argv + ["--out", str(out), "--quiet", "--checkpoint-every", str(CHECKPOINT_EVERY)]


def _finished(folder: Path) -> dict[str, Any] | None:
    """The run's ``training.json`` once it has done its steps, else None."""
    path = folder / "training.json"
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    done = record["steps_done"] >= record["steps_requested"]
    return record if done and record.get("stopped_by_signal") is None else None


def _run(argv: list[str], log: Path) -> None:
    """Run ``argv`` with its output appended to ``log``; RuntimeError if it fails."""
    with log.open("a") as file:
        file.write(f"\n$ {shlex.join(argv)}  # {time.strftime('%Y-%m-%d %H:%M:%S')}\n")
        file.flush()
        status = subprocess.run(argv, stdout=file, stderr=subprocess.STDOUT).returncode
    if status != 0:
        raise RuntimeError(f"{shlex.join(argv)} exited with {status}; see {log}")


def train_run(config: Config, env_id: str, n_joints: int, steps: int, seed: int, out: Path):
    """The run's ``training.json`` record, training (or resuming) it first if needed."""
    record = _finished(out)
    if record is not None:
        return record
    log = out.parent / f"{out.name}.log"
    if (out / "checkpoint" / "checkpoint.json").is_file():
        argv = [PKM_GYM, "train", "--resume", str(out), "--quiet"]
        _run([*argv, "--checkpoint-every", str(CHECKPOINT_EVERY)], log)
    else:
        _run(_train_command(config, env_id, n_joints, steps, seed, out), log)
    record = _finished(out)
    if record is None:
        raise RuntimeError(f"{out}: the run stopped before its {steps} env steps")
    return record


def evaluate(model: Path, env_id: str, env_kwargs: dict[str, Any], seeds: str, out: Path):
    """The bench records of ``sb3:model`` on the single-env ``seeds`` (benched, or the
    bench resumed, into ``out`` if it has not finished)."""
    path = out / "episodes.jsonl"
    planned = _seed_count(seeds)
    if not (path.is_file() and len(read_records(path)) >= planned):
        argv = [PKM_GYM, "bench", "--env", env_id, "--env-kwargs", json.dumps(env_kwargs)]
        argv += ["--seeds", seeds, "--controllers", f"sb3:{model}", "--workers", "1"]
        resume = ["--resume", str(out)] if (out / "run.json").is_file() else ["--out", str(out)]
        _run([*argv, *resume, "--quiet"], out.parent / f"{out.name}.log")
    return read_records(path)


def _seed_count(seeds: str) -> int:
    from ..harness.suites import parse_seeds

    return len(parse_seeds(seeds))


def holding_rates(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Fractions of ``records`` whose final RMS error is within each of ``THRESHOLDS_PX``,
    with 95 % Wilson intervals, and the median final error (px)."""
    finals = sorted(final_px(record) for record in records)
    row: dict[str, Any] = {"tasks": len(finals), "median_px": f"{np.median(finals):.2f}"}
    for threshold in THRESHOLDS_PX:
        hits = sum(value <= threshold for value in finals)
        low, high = wilson_interval(hits, len(finals))
        row[f"<= {threshold:g} px"] = (
            f"{100 * hits / len(finals):.0f} [{100 * low:.0f}-{100 * high:.0f}]"
        )
        row[f"rate_{threshold:g}"] = hits / len(finals)
    return row


def _append(folder: Path, table: str, row: dict[str, Any]) -> None:
    """Append ``row`` to ``table``.csv and .md in ``folder`` (headers on first write)."""
    csv_path, md_path = folder / f"{table}.csv", folder / f"{table}.md"
    shown = {k: v for k, v in row.items() if not k.startswith("rate_")}
    new = not csv_path.is_file()
    with csv_path.open("a", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)
    with md_path.open("a") as file:
        if new:
            file.write("| " + " | ".join(shown) + " |\n|" + "---|" * len(shown) + "\n")
        file.write("| " + " | ".join(str(v) for v in shown.values()) + " |\n")


def _done_names(folder: Path, table: str) -> set[str]:
    path = folder / f"{table}.csv"
    if not path.is_file():
        return set()
    with path.open() as file:
        return {row["run"] for row in csv.DictReader(file)}


def _row(name: str, config: Config, record: dict[str, Any], records: list) -> dict[str, Any]:
    return {
        "run": name,
        "algo": config.algo,
        "reward": config.reward,
        "utd": record.get("update_to_data", "-"),
        "hp": json.dumps(config.hp) if config.hp else "-",
        "env_steps": record["steps_done"],
        "wall_s": round(record["wall_s"]),
        **holding_rates(records),
    }


def sweep(out: Path, steps: int = SWEEP_STEPS, seeds: str = VALIDATION_SEEDS) -> Config:
    """Train and validate every ``SWEEP`` configuration; the best (highest rate within
    1 px on the validation tasks, then within 5 px)."""
    scores = {}
    for config in SWEEP:
        folder = out / "sweep" / config.name
        folder.parent.mkdir(parents=True, exist_ok=True)
        record = train_run(config, EYE_TO_HAND, 3, steps, 0, folder)
        evaluation = folder.with_name(f"{config.name}-val")
        records = evaluate(folder, EYE_TO_HAND, config.env_kwargs(3), seeds, evaluation)
        row = _row(config.name, config, record, records)
        scores[config.name] = (row["rate_1"], row["rate_5"])
        if config.name not in _done_names(out, "sweep"):
            _append(out, "sweep", row)
        print(f"sweep {config.name}: {row['<= 1 px']} within 1 px", flush=True)
    best = max(SWEEP, key=lambda config: scores[config.name])
    (out / "sweep_best.json").write_text(
        json.dumps({"best": best.name, "scores": scores}, indent=2)
    )
    return best


#: The budget runs, in the order the queue trains them: (config role, env id, joints,
#: seeds). The first seed of every cell comes before the second and third of any.
BUDGET = (
    ("best", EYE_TO_HAND, 3, (0,)),
    ("ppo", EYE_IN_HAND, 6, (0,)),
    ("best", EYE_TO_HAND, 6, (0,)),
    ("best", EYE_IN_HAND, 6, (0,)),
    ("best", EYE_TO_HAND, 3, (1, 2)),
    ("best", EYE_TO_HAND, 6, (1, 2)),
)


def budget(
    out: Path, best: Config, steps: int = BUDGET_STEPS, seeds: str = VALIDATION_SEEDS
) -> None:
    """Train the ``BUDGET`` runs at ``BUDGET_STEPS`` and validate each."""
    for role, env_id, n_joints, training_seeds in BUDGET:
        config = best if role == "best" else PPO
        view = "e2h" if env_id == EYE_TO_HAND else "eih"
        for seed in training_seeds:
            name = f"{config.name}_{view}_{n_joints}j_s{seed}"
            folder = out / "budget" / name
            folder.parent.mkdir(parents=True, exist_ok=True)
            record = train_run(config, env_id, n_joints, steps, seed, folder)
            evaluation = folder.with_name(f"{name}-val")
            kwargs = config.env_kwargs(n_joints, env_id)
            records = evaluate(folder, env_id, kwargs, seeds, evaluation)
            if name not in _done_names(out, "budget"):
                _append(out, "budget", _row(name, config, record, records))
            print(f"budget {name}: done", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="folder of the runs")
    parser.add_argument("--stage", choices=("sweep", "budget", "all"), default="all")
    parser.add_argument("--sweep-steps", type=int, default=SWEEP_STEPS)
    parser.add_argument("--budget-steps", type=int, default=BUDGET_STEPS)
    parser.add_argument("--validation-seeds", default=VALIDATION_SEEDS)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = args.validation_seeds
    best = sweep(args.out, args.sweep_steps, seeds) if args.stage in ("sweep", "all") else None
    if args.stage in ("budget", "all"):
        if best is None:
            name = json.loads((args.out / "sweep_best.json").read_text())["best"]
            best = next(config for config in SWEEP if config.name == name)
        budget(args.out, best, args.budget_steps, seeds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
