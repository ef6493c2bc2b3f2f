"""``pkm-gym train`` of the trainers that checkpoint at boundaries of their own loop:
DAgger and BC (iterations) and the learned Jacobian (epochs), started and resumed."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

from pkm_gym.cli.train.shared import boundary_run_done, command_line

#: DAgger settings that other options set: --steps, --num-envs and --expert.
IMITATION_SET_BY_OPTIONS = {"iterations": "--steps", "arms": "--num-envs", "expert": "--expert"}


def imitation_settings(hp: dict[str, Any], algo: str) -> dict[str, Any]:
    """``--hp``'s DAgger settings (``DaggerConfig``'s fields) for ``--algo dagger`` or
    ``bc``; ValueError for one that another option sets (BC's ``beta_decay`` is 1)."""
    for key, option in IMITATION_SET_BY_OPTIONS.items():
        if key in hp:
            raise ValueError(f"--hp {key}: with --algo {algo} {option} sets it")
    if algo == "bc" and "beta_decay" in hp:
        raise ValueError("--hp beta_decay: --algo bc keeps the expert's share at 1")
    return dict(hp)


def start_imitation(args: argparse.Namespace, env_id: str, env_kwargs: dict) -> int:
    """DAgger (or BC: beta 1 throughout) from ``--expert`` (default pkm), ``--steps`` env
    steps of collection (iterations of ``arms * horizon`` env steps)."""
    from pkm_gym.controllers.learning.imitation import DaggerConfig, imitate
    from pkm_gym.controllers.learning.state.checkpoints import settings_from_json

    given = {
        "arms": args.num_envs if args.num_envs > 1 else DaggerConfig.arms,
        "expert": DaggerConfig.expert if args.expert is None else args.expert,
        "beta_decay": 1.0 if args.algo == "bc" else DaggerConfig.beta_decay,
    }
    settings = given | imitation_settings(args.hp or {}, args.algo)
    config = settings_from_json(DaggerConfig, settings, "DAgger", ("net_arch",))
    iterations = max(1, args.steps // (config.arms * config.horizon))
    config = replace(config, iterations=iterations)
    record = imitate(
        env_id,
        env_kwargs,
        args.out,
        config,
        seed=args.seed,
        command=command_line(),
        checkpoint_every=args.checkpoint_every,
        max_wall_s=args.max_wall_s,
    )
    return boundary_run_done(record, args.out, "iterations", record["final_eval"])


def continue_imitation(args: argparse.Namespace, folder: Path, run: dict[str, Any]) -> int:
    """``train --resume DIR`` of DAgger or BC: on from its checkpoint to its iterations,
    or to those of a new ``--steps`` (env steps of ``arms * horizon`` an iteration)."""
    from pkm_gym.controllers.learning.imitation import resume_imitation

    config = run["config"]
    iterations = None
    if args.steps is not None:
        iterations = max(1, args.steps // (config["arms"] * config["horizon"]))
    record = resume_imitation(
        folder,
        iterations,
        command_line(),
        checkpoint_every=args.checkpoint_every,
        max_wall_s=args.max_wall_s,
    )
    return boundary_run_done(record, folder, "iterations", record["final_eval"])


def start_jacobian(args: argparse.Namespace, env_id: str, env_kwargs: dict) -> int:
    """A learned Jacobian (controllers/learning/jacobian/training.py) from ``--steps``
    random moves of ``--num-envs`` arms (default 1024)."""
    from pkm_gym.controllers.learning.jacobian.training import JacobianConfig, teach_jacobian

    arms = args.num_envs if args.num_envs > 1 else JacobianConfig.arms
    config = JacobianConfig(moves=args.steps, arms=arms)
    record = teach_jacobian(
        env_id,
        env_kwargs,
        args.out,
        config,
        args.seed,
        command_line(),
        progress=not args.quiet,
        checkpoint_every=args.checkpoint_every,
        max_wall_s=args.max_wall_s,
    )
    return boundary_run_done(record, args.out, "epochs", record["final_check"])


def continue_jacobian(args: argparse.Namespace, folder: Path, run: dict[str, Any]) -> int:
    """``train --resume DIR`` of a learned Jacobian: its moves collected again, then the
    fit from its checkpoint to its last epoch."""
    from pkm_gym.controllers.learning.jacobian.training import resume_jacobian

    moves = run["config"]["moves"]
    if args.steps is not None and args.steps != moves:
        raise ValueError(
            f"--steps {args.steps}: the learned Jacobian in {folder} is fitted to its "
            f"{moves} moves, over a schedule of its epochs; leave --steps out"
        )
    record = resume_jacobian(
        folder,
        command_line(),
        progress=not args.quiet,
        checkpoint_every=args.checkpoint_every,
        max_wall_s=args.max_wall_s,
    )
    return boundary_run_done(record, folder, "epochs", record["final_check"])
