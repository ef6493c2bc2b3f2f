"""The single env's attributes as ``gymnasium.vector.SyncVectorEnv`` reaches them through
the vector env: ``call``, ``get_attr`` and ``set_attr`` on the names that make sense for
the batch (``PER_ARM``, ``SHARED``, ``SETTABLE``)."""

from __future__ import annotations

import dataclasses
from typing import Any

from pkm_gym.envs.options import EnvOptions

#: Single-env attributes held one row per arm: ``get_attr`` gives arm i a copy of row
#: i (``q_goal`` rad, all joints; ``goal_px`` and ``features_px`` (2k,) px, the latest).
PER_ARM = ("q_goal", "goal_px", "features_px")
#: Single-env attributes the arms share: ``get_attr`` gives each arm the same object,
#: ``call`` runs a method once on the batch's arguments (``compute_reward`` is batched).
SHARED = (
    "n_joints",
    "n_points",
    "max_step",
    "success_px",
    "image_size",
    "options",
    "task",
    "compute_reward",
)
#: Options ``set_attr`` may change between steps (rad per step for ``max_step``).
SETTABLE = ("max_step",)


class SyncAttributes:
    """The part of ``PKMVectorEnv`` that gives the single env's attributes."""

    # What it reads of the env (``PKMVectorEnv.__init__`` sets them):
    num_envs: int
    options: EnvOptions

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """One result per arm: attribute ``name`` of ``PER_ARM`` or ``SHARED``, a shared
        method called once with the arguments (AttributeError for other names)."""
        if name in PER_ARM:
            rows = getattr(self, name)
            return tuple(rows[arm].copy() for arm in range(self.num_envs))
        if name not in SHARED:
            raise AttributeError(
                f"the vector env gives the arms' {', '.join(PER_ARM + SHARED)}; not {name!r}"
            )
        value = getattr(self, name)
        if callable(value):
            value = value(*args, **kwargs)
        return (value,) * self.num_envs

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute ``name`` of each arm (see ``call``)."""
        return self.call(name)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """Set option ``name`` of ``SETTABLE`` for every arm: one value, or a list or
        tuple of ``num_envs`` equal values (the arms share their options), validated as
        ``gym.make`` validates it."""
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(
                "Values must be a list or tuple with length equal to the number of "
                f"environments. Got `{len(values)}` values for {self.num_envs} environments."
            )
        if name not in SETTABLE:
            raise AttributeError(f"set_attr sets {', '.join(SETTABLE)} only, not {name!r}")
        if any(value != values[0] for value in values):
            raise ValueError(f"the arms share {name}: give one value for all of them")
        current = {
            field.name: getattr(self.options, field.name)
            for field in dataclasses.fields(self.options)
        }
        self.options = EnvOptions.from_kwargs(**{**current, name: values[0]})
