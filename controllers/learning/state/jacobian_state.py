"""The state of a learned-Jacobian fit between two epochs, as JSON values and numpy
arrays (no pickle), and back into a fit built as the run built it.

Kept: the network, Adam's moments and settings, the cosine LR schedule, the generator of
the minibatch order, the global generators, the epochs done, the learning-curve rows and
the fit's seconds so far. Not kept: the logged moves (2M moves of 6 joints are about
700 MB), which a resumed run collects again from the same seeded resets and action
generator; the sha256 of the moves and of the check against the exact Jacobian
(``data_digest``) is kept instead, and a resumed run whose data differ is refused.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import torch

from .checkpoints import global_rng_state, set_global_rng_state
from .torch_state import (
    generator_array,
    load_module,
    load_optimizer,
    load_scheduler,
    module_arrays,
    optimizer_state,
    set_generator,
)


def data_digest(arrays: list[np.ndarray], scale: float) -> str:
    """The sha256 of ``arrays`` (each one's dtype, shape and bytes, in order) and the
    output scale (px/rad): what the fit is fitted to and checked against."""
    digest = hashlib.sha256()
    for array in arrays:
        digest.update(f"{array.dtype.str}{array.shape};".encode())
        digest.update(np.ascontiguousarray(array).data)
    digest.update(repr(float(scale)).encode())
    return digest.hexdigest()


def run_state(
    network: torch.nn.Module,
    optimiser: torch.optim.Optimizer,
    schedule: torch.optim.lr_scheduler.LRScheduler,
    generator: torch.Generator,
    rows: list[tuple],
    fit_s: float,
    digest: str,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The state (module doc) as JSON values and arrays; ``fit_s``: the fit's seconds."""
    arrays = module_arrays(network, "network")
    groups, moments = optimizer_state(optimiser, "adam")
    arrays.update(moments)
    arrays["rng/order"] = generator_array(generator)
    record, global_arrays = global_rng_state()
    arrays.update(global_arrays)
    state = {
        "epochs_done": len(rows),
        "rows": [list(row) for row in rows],
        "fit_s": round(fit_s, 2),
        "adam": groups,
        "schedule": schedule.state_dict(),
        "data_sha256": digest,
        "rng": record,
    }
    return state, arrays


def set_run_state(
    state: dict[str, Any],
    arrays: dict[str, np.ndarray],
    network: torch.nn.Module,
    optimiser: torch.optim.Optimizer,
    schedule: torch.optim.lr_scheduler.LRScheduler,
    generator: torch.Generator,
    digest: str,
) -> list[tuple]:
    """Put ``run_state``'s state into the fit's objects (built afresh on the moves
    collected again, whose ``digest`` must be the checkpoint's) and the global
    generators; return the learning-curve rows so far."""
    if state["data_sha256"] != digest:
        raise ValueError(
            f"the moves collected again differ from those the checkpoint's fit was fitted "
            f"to (sha256 {digest[:12]}, the checkpoint's {str(state['data_sha256'])[:12]}): "
            "another env, numpy or pkm-gym version; start the run afresh"
        )
    rows = [tuple(row) for row in state["rows"]]
    if len(rows) != int(state["epochs_done"]):
        raise ValueError("the checkpoint's learning curve does not fit its epochs")
    load_module(network, arrays, "network")
    load_optimizer(optimiser, state["adam"], arrays, "adam")
    load_scheduler(schedule, state["schedule"])
    set_generator(generator, arrays["rng/order"])
    set_global_rng_state(state["rng"], arrays)
    return rows
