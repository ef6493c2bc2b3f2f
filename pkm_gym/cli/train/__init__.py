"""``pkm-gym train``: a policy trained on an env (stable-baselines3, sbx, DAgger or BC,
or a learned Jacobian), or cloned from a Minari dataset; checkpointed and resumable."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from pkm_gym.cli.arguments import (
    add_env_arguments,
    add_force_argument,
    at_least_one,
    json_object,
    non_negative,
    output_folder,
    positive,
)
from pkm_gym.cli.outputs import claim_output
from pkm_gym.cli.train.boundary import start_imitation, start_jacobian
from pkm_gym.cli.train.resume import resume_training
from pkm_gym.cli.train.shared import TRAIN_LOCK, checkpoint_every, command_line, trained

if TYPE_CHECKING:
    from pkm_gym.benchmarks.harness.suites import Suite

#: ``--algo``'s choices: SB3, its JAX twin sbx, imitation of pkm, the learned Jacobian.
ALGORITHMS = ("sac", "ppo", "sbx-sac", "sbx-tqc", "sbx-crossq", "dagger", "bc", "jacobian")


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``train`` command and its options."""
    train = commands.add_parser(
        "train",
        help="train a stable-baselines3 policy on an env",
        description="Train a policy. The run checkpoints into OUT/checkpoint at intervals "
        "and on Ctrl-C or SIGTERM, which stop it at its next checkpoint; --resume OUT "
        "continues it to the result an unbroken run reaches (docs/training.md).",
    )
    train.add_argument(
        "--algo",
        choices=ALGORITHMS,
        help="sac, ppo: stable-baselines3 reinforcement learning; sbx-sac, sbx-tqc, "
        "sbx-crossq: the same in JAX (the sbx extra), an update per env step; "
        "dagger, bc: imitation "
        "of the pkm controller (DAgger, or behaviour cloning); jacobian: a network J(q) "
        "learned from random moves (--steps of them), run as jacobian-net:DIR",
    )
    add_env_arguments(train, seeds=False, required=False)
    train.add_argument(
        "--steps",
        type=int,
        help="env steps to train for (with --resume: a new budget, at least the steps done; "
        "with --dataset: minibatches of 256, default 20000)",
    )
    train.add_argument(
        "--dataset",
        metavar="NAME",
        help="with --algo bc: clone the expert's steps of this Minari dataset (pkm-gym "
        "dataset; under MINARI_DATASETS_PATH) instead of collecting them",
    )
    train.add_argument(
        "--expert",
        metavar="SPEC",
        help="with --algo dagger or bc: the controller to imitate (default pkm; ibvs-exact, "
        "which reads the simulator's exact Jacobian, teaches imitation's upper bound)",
    )
    train.add_argument("--out", type=output_folder, help="output folder")
    train.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="continue the run in DIR from its checkpoint, with its own options",
    )
    _add_run_arguments(train)
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    add_force_argument(train)
    train.set_defaults(handler=run, train_parser=train)


def _add_run_arguments(train: argparse.ArgumentParser) -> None:
    """``train``'s options of how the run goes: checkpoints, seed, time, arms and
    hyperparameters."""
    train.add_argument(
        "--checkpoint-every",
        type=at_least_one,
        default=None,
        help="between checkpoints: env steps for sac and ppo (default 100000; at the first "
        "rollout boundary after them), iterations for dagger and bc, epochs for jacobian "
        "(default 1)",
    )
    train.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the policy's initialisation and the tasks (default: 0)",
    )
    train.add_argument(
        "--max-wall-s",
        type=non_negative,
        default=None,
        help="stop after this many seconds (default: no limit)",
    )
    train.add_argument(
        "--num-envs",
        type=at_least_one,
        default=None,
        help="arms of the native vector env stepped together (default 1: one env)",
    )
    train.add_argument(
        "--hp",
        type=json_object,
        default=None,
        metavar="JSON",
        help="sac, ppo, sbx-*: hyperparameters replacing the table's in rl_hyperparams.toml, "
        "as a JSON object (tables merged key by key), e.g. '{\"learning_rate\": 3e-4}'; "
        'dagger, bc: DaggerConfig\'s settings, e.g. \'{"goal_weight": 0.1, "refit_epochs": 4}\'',
    )
    train.add_argument(
        "--utd",
        type=positive,
        default=None,
        metavar="RATIO",
        help="sac, sbx-*: gradient steps per env step (the update-to-data ratio; with N "
        "arms, N * RATIO updates a step must be whole); default: the table's",
    )


def run(args: argparse.Namespace) -> int:
    """Train from ``--dataset``, resume ``--resume``, or start a run into ``--out``
    (holding its lock); the run's status (``train_shared.trained``)."""
    from pkm_gym.benchmarks.harness.run_folder import run_lock
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
    from pkm_gym.controllers.learning.state.checkpoints import has_checkpoint

    if args.dataset is not None:
        return _train_from_dataset(args)
    if args.resume is not None:
        return resume_training(args)
    given = {"--algo": args.algo, "--env": args.env, "--steps": args.steps, "--out": args.out}
    missing = [option for option, value in given.items() if value is None]
    if missing:  # a usage error, as argparse gives one: these are required without --resume
        args.train_parser.usage_error(
            f"the following arguments are required: {', '.join(missing)} (or --resume DIR)"
        )
    args.seed = 0 if args.seed is None else args.seed
    args.num_envs = 1 if args.num_envs is None else args.num_envs
    trainer = {"dagger": "imitation", "bc": "imitation"}.get(args.algo, args.algo)
    args.checkpoint_every = checkpoint_every(args.checkpoint_every, trainer)
    suite = ad_hoc_suite(args.env, args.env_kwargs or "", "0")
    claim_output(args.out, "--out", args.force, folder=True, run=has_checkpoint(args.out))
    with run_lock(args.out, TRAIN_LOCK, "pkm-gym train"):
        return _train_locked(args, suite)


def _train_locked(args: argparse.Namespace, suite: Suite) -> int:
    """``train`` once its folder is held: the algorithm's trainer."""
    if args.algo == "jacobian" and (args.hp is not None or args.utd is not None):
        raise ValueError("--hp and --utd go with sac, ppo and sbx-* (--hp also dagger, bc)")
    if args.algo in ("dagger", "bc") and args.utd is not None:
        raise ValueError(f"--utd goes with sac, ppo and sbx-*, not --algo {args.algo}")
    if args.expert is not None and args.algo not in ("dagger", "bc"):
        raise ValueError(f"--expert goes with --algo dagger or bc, not --algo {args.algo}")
    if args.algo in ("dagger", "bc"):
        return start_imitation(args, suite.env_id, suite.env_kwargs)
    if args.algo == "jacobian":
        return start_jacobian(args, suite.env_id, suite.env_kwargs)
    from pkm_gym.controllers.learning.training import train, utd_overrides

    overrides = dict(args.hp or {})
    if args.utd is not None:
        overrides |= utd_overrides(args.algo, args.utd, args.num_envs, overrides)
    result = train(
        args.algo,
        suite.env_id,
        suite.env_kwargs,
        args.steps,
        args.out,
        seed=args.seed,
        max_wall_s=args.max_wall_s,
        progress=not args.quiet,
        overrides=overrides,
        num_envs=args.num_envs,
        command=command_line(),
        checkpoint_every=args.checkpoint_every,
    )
    return trained(result)


def _train_from_dataset(args: argparse.Namespace) -> int:
    """``train --algo bc --dataset NAME``: behaviour cloning from a Minari dataset of
    ``pkm-gym dataset`` (controllers/learning/offline.py), ``--steps`` minibatches."""
    from pkm_gym.benchmarks.harness.run_folder import run_lock
    from pkm_gym.controllers.learning.offline import clone_dataset

    if args.algo != "bc":
        raise ValueError(
            "--dataset goes with --algo bc (DAgger labels the states its student drives "
            "into, which a dataset does not hold)"
        )
    options = {"--env": args.env, "--env-kwargs": args.env_kwargs, "--num-envs": args.num_envs}
    options |= {"--resume": args.resume, "--max-wall-s": args.max_wall_s}
    options |= {"--hp": args.hp, "--utd": args.utd, "--expert": args.expert}
    given = [option for option, value in options.items() if value not in (None, "")]
    if given:
        raise ValueError(f"{given[0]} does not go with --dataset: the dataset names its env")
    if args.out is None:
        args.train_parser.usage_error("the following arguments are required: --out")
    claim_output(args.out, "--out", args.force, folder=True)
    with run_lock(args.out, TRAIN_LOCK, "pkm-gym train"):
        seed = 0 if args.seed is None else args.seed
        record = clone_dataset(
            args.dataset, args.out, args.steps, seed=seed, command=command_line()
        )
    print(json.dumps({"out": str(args.out), **record["final_eval"]}, indent=2))
    return 0
