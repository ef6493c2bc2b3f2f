"""Build controllers by name: ``make("pkm", env, law="gradient")`` or, as on the command
line, ``make("pkm[law=gradient]", env)``; a trained stable-baselines3 policy with
``make("sb3:NAME", env)`` or ``make("sb3:PATH", env)``, or a learned Jacobian with
``make("jacobian-net:NAME", env)`` or ``"jacobian-net:PATH"``."""

from __future__ import annotations

import inspect
import json
import math
import re
import typing
from typing import Any

import gymnasium as gym

from pkm_gym.extras import require_extra
from pkm_gym.measurement import ServoSpec

from .base import Controller
from .broyden import BroydenController
from .ibvs import IBVSExactController, IBVSGoalController
from .ibvs_calibrated import IBVSCalibratedController
from .jacobian_net import LearnedJacobianController
from .pkm import PKMController

CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (
        PKMController,
        BroydenController,
        IBVSExactController,
        IBVSGoalController,
        IBVSCalibratedController,
    )
}


def register_controller(cls: type[Controller]) -> type[Controller]:
    """Add ``cls`` to ``CONTROLLERS`` under its ``name``, so that ``make`` and the harness
    (in this process) build it by name; returns ``cls``, so it serves as a class
    decorator. ValueError for a class that is not a ``Controller``, a missing name, a
    name with a character of the spec syntax (``[``, ``]``, ``:``, ``,``, ``=``) or one
    already taken (docs/adding-a-controller.md)."""
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ValueError(f"{cls!r} is not a subclass of pkm_gym.controllers.Controller")
    name = cls.name
    if not isinstance(name, str) or not name.strip() or name != name.strip():
        raise ValueError(f"{cls.__name__} needs a class attribute name = '...' to register")
    if any(char in name for char in "[]:,= "):
        raise ValueError(f"controller name {name!r} may not hold [ ] : , = or spaces")
    if name in CONTROLLERS:
        raise ValueError(f"controller name {name!r} is taken by {CONTROLLERS[name].__name__}")
    CONTROLLERS[name] = cls
    return cls


def parameters(name: str) -> list[str]:
    """Names of the keyword parameters that controller ``name`` accepts."""
    signature = inspect.signature(_lookup(name).__init__)
    return [p for p in signature.parameters if p not in ("self", "env", "spec_or_env")]


def _lookup(name: str) -> type[Controller]:
    if name not in CONTROLLERS:
        valid = ", ".join([*sorted(CONTROLLERS), f"{SB3_PREFIX}PATH", f"{JACOBIAN_PREFIX}PATH"])
        raise ValueError(f"unknown controller {name!r}; valid: {valid}")
    return CONTROLLERS[name]


SB3_PREFIX = "sb3:"
JACOBIAN_PREFIX = "jacobian-net:"
#: Controllers loaded from a trained model, built from the env they were trained for.
LEARNED_PREFIXES = (SB3_PREFIX, JACOBIAN_PREFIX)
#: How each annotated type of a constructor parameter is named in errors.
KIND_NAMES = {bool: "true or false", int: "an integer", float: "a finite number", str: "text"}


_SPEC = re.compile(r"^(?P<name>[^\[\]]+)(\[(?P<params>.*)\])?$")


def parse_controller(spec: str) -> tuple[str, dict[str, Any]]:
    """``"pkm[law=gradient,gain=0.5]"`` -> ("pkm", {"law": "gradient", "gain": 0.5}).
    Values are read as JSON where they parse (numbers, true/false), else as text; a
    parameter without a name or given twice is refused."""
    match = _SPEC.match(spec.strip())
    if match is None:
        raise ValueError(f"controller spec {spec!r} is not NAME or NAME[key=value,...]")
    params: dict[str, Any] = {}
    for item in filter(None, (match["params"] or "").split(",")):
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or not key:
            raise ValueError(f"controller parameter {item!r} in {spec!r} is not key=value")
        if key in params:
            raise ValueError(f"controller parameter {key!r} given twice in {spec!r}")
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value
    return match["name"].strip(), params


def _fits(value: Any, kind: Any) -> bool:
    if kind is type(None):
        return value is None
    if kind in (int, float) and isinstance(value, bool):
        return False  # booleans are not numbers
    if kind is float:
        return isinstance(value, int | float) and math.isfinite(value)
    return isinstance(value, kind)


def _check_values(name: str, cls: type[Controller], params: dict[str, Any]) -> None:
    """ValueError naming the first parameter whose value is not of the type that ``cls``
    annotates it with (numbers finite, booleans not numbers, null only where allowed)."""
    hints = typing.get_type_hints(cls.__init__)
    for key, value in params.items():
        hint = hints.get(key, object)  # unannotated: any value
        kinds = typing.get_args(hint) or (hint,)
        if not any(_fits(value, kind) for kind in kinds):
            allowed = " or ".join(KIND_NAMES.get(kind, "null") for kind in kinds)
            raise ValueError(f"{name}: {key}={value!r} is not valid: must be {allowed}")


def _check_known(label: str, params: dict[str, Any], valid: list[str]) -> None:
    """ValueError naming the parameters not in ``valid``, and the valid ones."""
    unknown = set(params) - set(valid)
    if unknown:
        raise ValueError(f"unknown parameters {sorted(unknown)} for {label}; valid: {valid}")


def make(name: str, spec_or_env: ServoSpec | gym.Env, **params: Any) -> Controller:
    """The controller ``name`` for an arm and camera (a ``ServoSpec``, or a pkm-gym env,
    which has one); ValueError for unknown names, parameters or values of the wrong type.
    ``name`` may carry parameters as on the command line, ``"pkm[law=gradient]"``
    (``parse_controller``), beside or instead of keyword arguments; a parameter given
    both ways is refused. ``"sb3:NAME"`` loads the shipped model NAME
    (``controllers.shipped_models``) and ``"sb3:PATH"`` a model of one's own: a folder
    that ``pkm-gym train --out`` wrote, or with ``trust=True`` a pickle-based SB3 file;
    ``"jacobian-net:NAME"`` or ``"jacobian-net:PATH"`` a learned Jacobian
    (``jacobian_net``); all need the env they run on."""
    spec = name
    name, given = parse_controller(spec)
    both = sorted(set(given) & set(params))
    if both:
        raise ValueError(
            f"controller parameter {both[0]!r} given both in {spec!r} and as a keyword argument"
        )
    params = {**given, **params}
    if name.startswith(SB3_PREFIX):
        require_extra("rl", f"controller {name!r}")
        from .learned import SB3Policy

        _check_known("sb3", params, ["deterministic", "trust"])
        _check_values(name, SB3Policy, params)
        return SB3Policy(spec_or_env, name[len(SB3_PREFIX) :], **params)
    if name.startswith(JACOBIAN_PREFIX):
        _check_known("jacobian-net", params, ["gain", "damping"])
        _check_values(name, LearnedJacobianController, params)
        return LearnedJacobianController(spec_or_env, name[len(JACOBIAN_PREFIX) :], **params)
    cls = _lookup(name)
    _check_known(repr(name), params, parameters(name))
    _check_values(name, cls, params)
    return cls(spec_or_env, **params)
