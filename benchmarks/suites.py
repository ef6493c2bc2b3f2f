"""Task suites: an env id, its kwargs and an explicit list of seeds. Seeds make every
episode reproducible bit for bit (``env.reset(seed=s)``)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
from pkm_gym.controllers.shipped_models import shipped_models

import pkm_gym  # noqa: F401  (registers the env ids)

# Tasks within 1 rad per joint of the goal: local visual servoing, what these
# controllers are for. With goals and starts drawn over the whole joint ranges even the
# exact-Jacobian oracle solves under half of the 6-joint tasks in 200 steps, so those
# suites would rank nothing; the report's 2-DOF examples keep their full ranges.
LOCAL_TASKS = {"goal_radius": 1.0}


@dataclass(frozen=True)
class Suite:
    """One task family: ``env_id`` made with ``env_kwargs``, run on ``seeds``."""

    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    seeds: tuple[int, ...] = tuple(range(10))
    #: Controllers run on this suite only (learned policies trained for its env).
    extra_controllers: tuple[str, ...] = ()

    @property
    def label(self) -> str:
        """Short name, e.g. ``Puma560EyeToHand 6j image``."""
        name = self.env_id.split("/")[-1].removesuffix("-v0")
        kwargs = dict(self.env_kwargs)
        parts = [name, f"{kwargs.pop('n_joints', 6)}j"]
        if kwargs.pop("features", "model") == "image":
            parts.append("image")
        kwargs.pop("goal_radius", None)
        parts += [f"{key}={value}" for key, value in sorted(kwargs.items())]
        return " ".join(parts)

    def make_env(self, **extra: Any) -> gym.Env:
        """The env, with privileged info on unless the kwargs say otherwise: the harness
        scores Jacobian estimates against it and the oracle baselines read it."""
        return gym.make(self.env_id, **{"privileged_info": True, **self.env_kwargs, **extra})


def parse_seeds(text: str) -> tuple[int, ...]:
    """Seeds from ``"0-99"``, ``"3"`` or ``"1,5,9"`` (ranges inclusive)."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                first, last = part.split("-", 1)
                seeds.extend(range(int(first), int(last) + 1))
            else:
                seeds.append(int(part))
    except ValueError as error:
        raise ValueError(f"seeds must look like 0-99 or 1,5,9; got {text!r}") from error
    if not seeds or min(seeds) < 0:
        raise ValueError(f"seeds must be non-negative and non-empty; got {text!r}")
    return tuple(seeds)


def ad_hoc_suite(env_id: str, env_kwargs_json: str, seeds: str) -> Suite:
    """A suite from command-line text, with a clear error for unknown ids or bad JSON."""
    if env_id not in gym.registry:
        known = ", ".join(sorted(k for k in gym.registry if k.startswith("pkm_gym/")))
        raise ValueError(f"unknown env {env_id!r}; pkm-gym ids: {known}")
    try:
        kwargs = json.loads(env_kwargs_json) if env_kwargs_json else {}
    except json.JSONDecodeError as error:
        raise ValueError(f"--env-kwargs is not valid JSON: {error}") from error
    if not isinstance(kwargs, dict):
        raise ValueError("--env-kwargs must be a JSON object")
    return Suite(env_id, kwargs, parse_seeds(seeds))


def _ids(*names: str) -> list[str]:
    return [f"pkm_gym/{name}-v0" for name in names]


def _shipped(*names: str) -> tuple[str, ...]:
    """``sb3:NAME`` for those of ``names`` that are shipped."""
    return tuple(f"sb3:{name}" for name in names if name in shipped_models())


ALL_IDS = _ids("Puma560EyeToHand", "Puma560EyeInHand", "Js10EyeToHand", "Js10EyeInHand")
HUNDRED = tuple(range(100))

PUMA_3J_POLICIES = _shipped("puma560_eye_to_hand_3j_sac", "puma560_eye_to_hand_3j_ppo")
PUMA_6J_POLICIES = _shipped("puma560_eye_to_hand_6j_sac")


def _local(env_id: str, n_joints: int) -> Suite:
    extra = {(ALL_IDS[0], 3): PUMA_3J_POLICIES, (ALL_IDS[0], 6): PUMA_6J_POLICIES}
    kwargs = {"n_joints": n_joints, **LOCAL_TASKS}
    return Suite(env_id, kwargs, HUNDRED, extra.get((env_id, n_joints), ()))


SUITES: dict[str, list[Suite]] = {
    # CI: a few easy 3-joint tasks, model features, and the shipped 3-joint policies.
    "smoke": [
        Suite(ALL_IDS[0], {"n_joints": 3, "goal_radius": 0.3}, tuple(range(4)), PUMA_3J_POLICIES),
    ],
    # Every env with 3 and 6 joints, image features (slower: every step renders) on the
    # 6-joint PUMA, and the report's two 2-DOF examples (Table 2.1 arm with the fixed
    # camera and the hand origin as the point; the far landmark seen from the wrist).
    "default": [
        *(_local(env_id, n) for env_id in ALL_IDS for n in (3, 6)),
        Suite(ALL_IDS[0], {"n_joints": 6, "features": "image", **LOCAL_TASKS}, tuple(range(20))),
        Suite(ALL_IDS[0], {"n_joints": 2, "n_markers": 1}, HUNDRED),
        Suite(ALL_IDS[1], {"n_joints": 2, "n_markers": 1, "landmarks": "far"}, HUNDRED),
    ],
}


def get_suite(name: str) -> list[Suite]:
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; valid: {', '.join(SUITES)}")
    return SUITES[name]
