"""What the runs of ``pkm-gym train`` share, whichever trainer: the folder's lock, the
checkpoint interval's defaults, the command line a run records, and the summary each
prints when it ends."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pkm_gym.controllers.learning.training import TrainResult

#: The lock a training run holds on its --out folder while it runs (it writes its files
#: at the end, so the folder alone would not stop a second run into it).
TRAIN_LOCK = "train.lock"
#: ``--checkpoint-every``'s default, env steps: ``controllers.checkpoints.DEFAULT_EVERY``
#: (a test checks they agree; importing it here would load torch for every command).
CHECKPOINT_EVERY = 100_000
#: The trainers that checkpoint at boundaries of their own loop, which
#: ``--checkpoint-every`` counts (DAgger's iterations, the learned Jacobian's epochs;
#: default: every one), by ``checkpoint.json``'s ``trainer``; the others count env steps.
BOUNDARY_TRAINERS = frozenset({"imitation", "jacobian"})


def checkpoint_every(given: int | None, trainer: str) -> int:
    """``--checkpoint-every`` as given, or its default for ``trainer``."""
    if given is not None:
        return given
    return 1 if trainer in BOUNDARY_TRAINERS else CHECKPOINT_EVERY


def command_line() -> str:
    """The ``pkm-gym`` command line of this process, as a run records it."""
    return "pkm-gym " + shlex.join(sys.argv[1:])


def train_summary(result: TrainResult) -> dict[str, Any]:
    """``train``'s ``TrainResult`` as JSON values (paths as text, numbers as numbers),
    with the controller that runs the policy and the files it loads (``sb3:FOLDER``
    reads those, never the pickle-based model.zip)."""
    from pkm_gym.controllers.models.policy_files import (
        DESCRIPTION_FILE,
        NORMALIZER_FILE,
        WEIGHTS_FILE,
    )

    summary = {
        key: str(value) if isinstance(value, Path) else value for key, value in vars(result).items()
    }
    loaded = [result.folder / name for name in (DESCRIPTION_FILE, WEIGHTS_FILE, NORMALIZER_FILE)]
    summary["controller"] = f"sb3:{result.folder}"
    summary["controller_files"] = [str(path) for path in loaded if path.is_file()]
    return summary


def trained(result: TrainResult) -> int:
    """Print a run's summary; a run stopped by a signal says how to resume it (status
    128 + the signal's number, as the shell gives a process it stopped)."""
    import signal

    print(json.dumps(train_summary(result), indent=2))
    if result.stopped_by is None:
        return 0
    print(
        f"stopped by {signal.Signals(result.stopped_by).name} at {result.steps_done} env "
        f"steps, checkpointed; resume with: pkm-gym train --resume "
        f"{shlex.quote(str(result.folder))}",
        file=sys.stderr,
    )
    return 128 + result.stopped_by


def boundary_run_done(
    record: dict[str, Any], folder: Path, unit: str, final: dict[str, Any] | None
) -> int:
    """Print the summary of a DAgger or Jacobian run (``unit``: what its boundaries
    count); a run stopped by a signal says how to resume it (status 128 + the signal's
    number, as the shell gives a process it stopped)."""
    import signal

    done = record[f"{unit}_done"]
    print(json.dumps({"out": str(folder), f"{unit}_done": done, **(final or {})}, indent=2))
    name = record["stopped_by_signal"]
    if name is None:
        return 0
    print(
        f"stopped by {name} after {done} {unit}, checkpointed; resume with: pkm-gym "
        f"train --resume {shlex.quote(str(folder))}",
        file=sys.stderr,
    )
    return 128 + signal.Signals[name].value
