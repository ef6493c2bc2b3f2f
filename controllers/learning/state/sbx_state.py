"""The JAX half of an sbx run's state (SAC, TQC, CrossQ) as JSON values and numpy
arrays, no pickle: every flax train state of the model and its policy (parameters,
target parameters, optimiser state with its injected learning rate, step counter,
CrossQ's batch statistics) and the three JAX keys (the algorithm's and the policy's
sampling and noise keys). The rest of the run (counters, replay buffer, normaliser,
env, numpy and torch generators) is the stable-baselines3 state of ``sb3_state``.
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
import numpy as np
from flax import serialization, traverse_util
from flax.training.train_state import TrainState

#: The JAX keys an sbx run draws from, as dotted attributes of the model.
KEYS = ("key", "policy.key", "policy.noise_key")
PREFIX = "jax"


def _owner(model: Any, dotted: str) -> tuple[Any, str]:
    *path, name = dotted.split(".")
    owner = model
    for part in path:
        owner = getattr(owner, part)
    return owner, name


def _train_states(model: Any) -> dict[str, TrainState]:
    """The model's and its policy's flax train states by dotted attribute name."""
    found = {}
    for owner_name, owner in (("", model), ("policy.", model.policy)):
        for name, value in vars(owner).items():
            if isinstance(value, TrainState):
                found[owner_name + name] = value
    return found


def is_sbx_model(model: Any) -> bool:
    """Whether ``model`` keeps its networks in flax train states (an sbx algorithm)."""
    return hasattr(model, "policy") and bool(_train_states(model))


def jax_state(model: Any, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Store the train states and keys of ``model`` in ``arrays``; return the record
    (which train states, and the paths of their empty nodes, which hold no array)."""
    record: dict[str, Any] = {"train_states": {}}
    for name, state in _train_states(model).items():
        flat = traverse_util.flatten_dict(
            serialization.to_state_dict(state), keep_empty_nodes=True, sep="/"
        )
        empty = []
        for path, leaf in flat.items():
            if leaf is traverse_util.empty_node:
                empty.append(path)
            else:
                arrays[f"{PREFIX}/{name}/{path}"] = np.array(leaf, copy=True)
        record["train_states"][name] = sorted(empty)
    for dotted in KEYS:
        owner, attribute = _owner(model, dotted)
        arrays[f"{PREFIX}-key/{dotted}"] = np.array(getattr(owner, attribute), copy=True)
    return record


def set_jax_state(model: Any, record: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Put ``jax_state``'s record and arrays into ``model`` (built as the run built it)."""
    states = _train_states(model)
    if set(states) != set(record["train_states"]):
        raise ValueError(
            f"the checkpoint's train states {sorted(record['train_states'])} are not this "
            f"model's {sorted(states)}"
        )
    for name, state in states.items():
        start = f"{PREFIX}/{name}/"
        flat: dict[str, Any] = {
            key[len(start) :]: jnp.asarray(value)
            for key, value in arrays.items()
            if key.startswith(start)
        }
        flat.update({path: traverse_util.empty_node for path in record["train_states"][name]})
        saved = traverse_util.unflatten_dict(flat, sep="/")
        owner, attribute = _owner(model, name)
        setattr(owner, attribute, serialization.from_state_dict(state, saved))
    for dotted in KEYS:
        owner, attribute = _owner(model, dotted)
        setattr(owner, attribute, jnp.asarray(arrays[f"{PREFIX}-key/{dotted}"]))
