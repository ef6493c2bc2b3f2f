"""``pkm-gym train --resume DIR``: the run in DIR on from its checkpoint, whichever its
trainer, with the options it was started with."""

from __future__ import annotations

import argparse
import json

from pkm_gym.cli.train.boundary import continue_imitation, continue_jacobian
from pkm_gym.cli.train.shared import TRAIN_LOCK, checkpoint_every, command_line, trained

#: The options a resumed run takes from its checkpoint's ``run``, by its key there.
RESUMED_OPTIONS = (
    ("--algo", "algo"),
    ("--env", "env_id"),
    ("--env-kwargs", "env_kwargs"),
    ("--seed", "seed"),
    ("--num-envs", "num_envs"),
)


def resume_training(args: argparse.Namespace) -> int:
    """``train --resume DIR``: the run in DIR from its checkpoint, with its own options;
    those given again must be the checkpoint's."""
    from pkm_gym.benchmarks.harness.run_folder import run_lock
    from pkm_gym.controllers.learning.state.checkpoints import read_record
    from pkm_gym.controllers.learning.training import TRAINER, resume

    folder = args.resume
    if args.out is not None and args.out.resolve() != folder.resolve():
        raise ValueError("--resume continues the run in its own folder: leave out --out")
    if args.force:
        raise ValueError("--resume keeps the run it continues: leave out --force")
    if args.hp is not None or args.utd is not None or args.expert is not None:
        raise ValueError(
            "--resume trains with the run's own hyperparameters and expert: leave out "
            "--hp, --utd and --expert"
        )
    if not folder.is_dir():
        raise ValueError(f"--resume {folder}: no such folder")
    with run_lock(folder, TRAIN_LOCK, "pkm-gym train"):
        record = read_record(folder)
        run = record.get("run", {})
        for option, key in RESUMED_OPTIONS:
            shown = getattr(args, option[2:].replace("-", "_"))
            value = json.loads(shown) if option == "--env-kwargs" and shown else shown
            if value not in (None, "") and value != run.get(key):
                raise ValueError(
                    f"{option} {shown}: the run in {folder} has {run.get(key)!r}; leave it "
                    "out to resume that run"
                )
        trainer = record.get("trainer")
        args.checkpoint_every = checkpoint_every(args.checkpoint_every, trainer)
        if trainer == "imitation":
            return continue_imitation(args, folder, run)
        if trainer == "jacobian":
            return continue_jacobian(args, folder, run)
        if trainer != TRAINER:
            raise ValueError(f"{folder} holds a checkpoint of {trainer!r}")
        result = resume(
            folder,
            steps=args.steps,
            max_wall_s=args.max_wall_s,
            progress=not args.quiet,
            command=command_line(),
            checkpoint_every=args.checkpoint_every,
        )
    return trained(result)
