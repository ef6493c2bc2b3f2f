"""The state of torch objects as JSON values and numpy arrays (no pickle), for the
checkpoints of trainers that own their torch loop (DAgger, the learned Jacobian), and back
into objects built as the run built them.

Modules: their ``state_dict`` tensors. Optimisers: each parameter's moments as arrays,
the param groups (learning rate, betas, ...) as JSON. LR schedulers: their
``state_dict``, which is JSON values already. Generators: torch's byte state. Whatever is
put back must have the names, shapes and types of the object it goes into (ValueError
otherwise), so a checkpoint of another run cannot be loaded half-way.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


def module_arrays(module: torch.nn.Module, prefix: str) -> dict[str, np.ndarray]:
    """``module``'s parameters and buffers as arrays under ``prefix/NAME``."""
    return {
        f"{prefix}/{name}": tensor.detach().cpu().numpy().copy()
        for name, tensor in module.state_dict().items()
    }


def _under(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    start = prefix + "/"
    return {key[len(start) :]: value for key, value in arrays.items() if key.startswith(start)}


def load_module(module: torch.nn.Module, arrays: dict[str, np.ndarray], prefix: str) -> None:
    """Put ``module_arrays``'s arrays back into ``module`` (ValueError unless the names
    and shapes are the module's)."""
    saved = _under(arrays, prefix)
    own = module.state_dict()
    if saved.keys() != own.keys():
        raise ValueError(f"the checkpoint's {prefix} has other tensors than this run's")
    for name, tensor in own.items():
        if saved[name].shape != tuple(tensor.shape):
            raise ValueError(f"the checkpoint's {prefix}/{name} has shape {saved[name].shape}")
    module.load_state_dict({name: torch.from_numpy(value.copy()) for name, value in saved.items()})


def optimizer_state(
    optimizer: torch.optim.Optimizer, prefix: str
) -> tuple[list[dict[str, Any]], dict[str, np.ndarray]]:
    """``optimizer``'s param groups (JSON values) and its moments (arrays under
    ``prefix/INDEX/NAME``, INDEX the parameter's place in the groups)."""
    state = optimizer.state_dict()
    arrays = {}
    for index, moments in state["state"].items():
        for name, value in moments.items():
            if not isinstance(value, torch.Tensor):
                raise TypeError(f"cannot checkpoint the optimiser's {type(value)} {name}")
            arrays[f"{prefix}/{index}/{name}"] = value.detach().cpu().numpy().copy()
    groups = [
        {key: list(value) if isinstance(value, tuple) else value for key, value in group.items()}
        for group in state["param_groups"]
    ]
    return groups, arrays


def load_optimizer(
    optimizer: torch.optim.Optimizer,
    groups: list[dict[str, Any]],
    arrays: dict[str, np.ndarray],
    prefix: str,
) -> None:
    """Put ``optimizer_state``'s groups and moments back into ``optimizer``, built on the
    same parameters (ValueError unless the groups' settings and the moments' shapes fit)."""
    own = optimizer.state_dict()["param_groups"]
    if not isinstance(groups, list) or len(groups) != len(own):
        raise ValueError("the checkpoint's optimiser has other param groups than this run's")
    restored = []
    for saved, group in zip(groups, own, strict=True):
        if not isinstance(saved, dict) or saved.keys() - {"initial_lr"} != group.keys() - {
            "initial_lr"
        }:
            raise ValueError("the checkpoint's optimiser settings are not this run's")
        if saved["params"] != group["params"]:
            raise ValueError("the checkpoint's optimiser is over other parameters")
        restored.append(
            {k: tuple(v) if isinstance(group.get(k), tuple) else v for k, v in saved.items()}
        )
    parameters = [p for group in optimizer.param_groups for p in group["params"]]
    moments: dict[int, dict[str, torch.Tensor]] = {}
    for key, value in _under(arrays, prefix).items():
        index, name = key.split("/", 1)
        if not index.isdigit() or int(index) >= len(parameters):
            raise ValueError(f"the checkpoint's {prefix}/{key} is of no parameter of this run")
        if name != "step" and value.shape != tuple(parameters[int(index)].shape):
            raise ValueError(f"the checkpoint's {prefix}/{key} has shape {value.shape}")
        moments.setdefault(int(index), {})[name] = torch.from_numpy(value.copy())
    optimizer.load_state_dict({"state": moments, "param_groups": restored})


def load_scheduler(scheduler: Any, state: dict[str, Any]) -> None:
    """Put a scheduler's ``state_dict`` (JSON values) back (ValueError unless its entries
    and their types are those of ``scheduler``'s own)."""
    own = scheduler.state_dict()
    if not isinstance(state, dict) or state.keys() != own.keys():
        raise ValueError("the checkpoint's LR schedule is not this run's")
    for key, value in own.items():
        if type(state[key]) is not type(value) and not (
            isinstance(value, float) and type(state[key]) is int
        ):
            raise ValueError(f"the checkpoint's LR schedule has a {type(state[key])} {key}")
    scheduler.load_state_dict(state)


def generator_array(generator: torch.Generator) -> np.ndarray:
    """A torch generator's state as a uint8 array."""
    return generator.get_state().numpy().copy()


def set_generator(generator: torch.Generator, state: np.ndarray) -> None:
    """Put ``generator_array``'s state back (ValueError if it is no generator state)."""
    if state.dtype != np.uint8 or state.shape != tuple(generator.get_state().shape):
        raise ValueError("the checkpoint's torch generator state has another shape")
    generator.set_state(torch.from_numpy(state.copy()))
