"""Build controllers by name: ``make("pkm", env, law="gradient")``, or a saved
stable-baselines3 policy with ``make("sb3:PATH", env)``."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
from pkm_gym.controllers.base import Controller
from pkm_gym.controllers.broyden import BroydenController
from pkm_gym.controllers.ibvs import IBVSExactController, IBVSGoalController
from pkm_gym.controllers.pkm import PKMController
from pkm_gym.controllers.shipped_models import resolve_model

CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (PKMController, BroydenController, IBVSExactController, IBVSGoalController)
}


def parameters(name: str) -> list[str]:
    """Names of the keyword parameters that controller ``name`` accepts."""
    signature = inspect.signature(_lookup(name).__init__)
    return [p for p in signature.parameters if p not in ("self", "env")]


def _lookup(name: str) -> type[Controller]:
    if name not in CONTROLLERS:
        valid = ", ".join([*sorted(CONTROLLERS), f"{SB3_PREFIX}PATH"])
        raise ValueError(f"unknown controller {name!r}; valid: {valid}")
    return CONTROLLERS[name]


SB3_PREFIX = "sb3:"


def make(name: str, env: gym.Env, **params: Any) -> Controller:
    """The controller ``name`` for ``env``; ValueError for unknown names or parameters.
    ``"sb3:PATH"`` loads a stable-baselines3 model saved at PATH (``.zip``), or the
    shipped model of that name (``controllers.shipped_models``)."""
    if name.startswith(SB3_PREFIX):
        from pkm_gym.controllers.learned import SB3Policy

        return SB3Policy(env, str(resolve_model(name[len(SB3_PREFIX) :])), **params)
    cls = _lookup(name)
    unknown = set(params) - set(parameters(name))
    if unknown:
        raise ValueError(
            f"unknown parameters {sorted(unknown)} for {name!r}; valid: {parameters(name)}"
        )
    return cls(env, **params)
