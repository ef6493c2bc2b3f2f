"""The state of a DAgger (or BC) run between two iterations, as JSON values and numpy
arrays (no pickle), and back into a student built as the run built it.

What the rest of the run depends on: the student's weights, the labelled observations,
labels and RMS errors so far, the iterations done, the env steps, the learning-curve
rows, the mixture's numpy generator, the refit's torch generator and the global
generators (Python's, numpy's, torch's). Not kept, because each iteration starts it afresh: the
refit's optimiser (each refit builds a new Adam), the envs (every collection and every
evaluation begins with a seeded reset of every arm) and the experts (reset with the
arms).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from pkm_gym.envs.generators import generator_from_state, generator_state

from .checkpoints import global_rng_state, set_global_rng_state
from .torch_state import (
    generator_array,
    load_module,
    module_arrays,
    set_generator,
)


@dataclass
class Progress:
    """Where a run stands at an iteration boundary: iterations and env steps done, the
    labelled data (Dict observations, labels and RMS image errors in px, one row per
    labelled state, in the order collected) and the learning-curve rows."""

    iterations_done: int = 0
    env_steps: int = 0
    data: dict[str, np.ndarray] = field(default_factory=dict)
    labels: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.float32))
    rows: list[tuple] = field(default_factory=list)
    errors_px: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.float32))


def run_state(
    progress: Progress,
    policy: torch.nn.Module,
    rng: np.random.Generator,
    generator: torch.Generator,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The state (module doc) as JSON values and arrays."""
    arrays = module_arrays(policy, "student")
    arrays.update({f"data/{key}": value for key, value in progress.data.items()})
    arrays["labels"] = progress.labels
    arrays["errors_px"] = progress.errors_px
    arrays["rng/refit"] = generator_array(generator)
    record, global_arrays = global_rng_state()
    arrays.update(global_arrays)
    state = {
        "iterations_done": progress.iterations_done,
        "env_steps": progress.env_steps,
        "labelled_rows": int(len(progress.labels)),
        "rows": [list(row) for row in progress.rows],
        "mixture_rng": generator_state(rng),
        "rng": record,
    }
    return state, arrays


def set_run_state(
    state: dict[str, Any],
    arrays: dict[str, np.ndarray],
    policy: torch.nn.Module,
    generator: torch.Generator,
    observation_keys: list[str],
) -> tuple[Progress, np.random.Generator]:
    """Put ``run_state``'s state into ``policy`` and ``generator`` and the global
    generators; return the progress and the mixture's generator. ValueError unless the
    arrays fit the run (its student, its observation keys, the rows recorded)."""
    load_module(policy, arrays, "student")
    rows = int(state["labelled_rows"])
    keys = sorted(key[len("data/") :] for key in arrays if key.startswith("data/"))
    if rows and keys != sorted(observation_keys):
        raise ValueError(f"the checkpoint's data have keys {keys}, this run's {observation_keys}")
    data = {key: arrays[f"data/{key}"] for key in keys}
    labels = arrays["labels"]
    # A checkpoint from before errors were kept: unknown errors, off the goal.
    errors = arrays.get("errors_px", np.full(rows, np.nan, dtype=np.float32))
    if len(labels) != rows or len(errors) != rows or any(len(v) != rows for v in data.values()):
        raise ValueError(f"the checkpoint's data do not have its {rows} labelled rows")
    curve = [tuple(row) for row in state["rows"]]
    if len(curve) != int(state["iterations_done"]) or (curve and curve[-1][1] != rows):
        raise ValueError("the checkpoint's learning curve does not fit its data")
    set_generator(generator, arrays["rng/refit"])
    set_global_rng_state(state["rng"], arrays)
    done, steps = int(state["iterations_done"]), int(state["env_steps"])
    progress = Progress(done, steps, data, labels, curve, errors)
    return progress, generator_from_state(state["mixture_rng"])
