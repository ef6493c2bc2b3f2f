"""Task suites: an env id, its kwargs, an explicit list of seeds and the controllers to
run, under a unique name. Seeds make every episode reproducible bit for bit
(``env.reset(seed=s)``). The shipped suites are TOML files in ``suite_files/``."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

import pkm_gym  # noqa: F401  (registers the env ids)
from pkm_gym.files.nesting import loads_json

# Tasks within 1 rad per joint of the goal: local visual servoing, what these
# controllers are for (the shipped suites set it in their TOML files).
LOCAL_TASKS = {"start_within_rad": 1.0}

SUITE_FILES = Path(__file__).parent / "suite_files"


@dataclass(frozen=True)
class Suite:
    """One task family: ``env_id`` made with ``env_kwargs``, run on ``seeds`` with
    ``controllers`` and its own ``extra_controllers``; ``name`` (default: the label)
    keys its records."""

    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    seeds: tuple[int, ...] = tuple(range(10))
    #: Controllers run on this suite only (learned policies trained for its env); they
    #: stay when the command line replaces ``controllers``.
    extra_controllers: tuple[str, ...] = ()
    name: str = ""
    controllers: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.name:
            object.__setattr__(self, "name", self.label)

    @property
    def label(self) -> str:
        """Short name from the env and kwargs, e.g. ``Puma560EyeToHand 6j image``."""
        name = self.env_id.split("/")[-1].removesuffix("-v0")
        kwargs = dict(self.env_kwargs)
        parts = [name, f"{kwargs.pop('n_joints', 6)}j"]
        if kwargs.pop("features", "model") == "image":
            parts.append("image")
        parts += [f"{key}={value}" for key, value in sorted(kwargs.items())]
        return " ".join(parts)

    @property
    def specs(self) -> tuple[str, ...]:
        """Every controller run on this suite: ``controllers``, then its extra ones."""
        return (*self.controllers, *self.extra_controllers)

    def make_env(self, **extra: Any) -> gym.Env:
        """The env, with privileged info on unless the kwargs say otherwise: the harness
        scores Jacobian estimates against it and the oracle baselines read it."""
        return gym.make(self.env_id, **{"privileged_info": True, **self.env_kwargs, **extra})


#: The most seeds one suite may run (one episode each per controller); more are refused
#: before any is listed.
MAX_SEEDS = 1_000_000


def parse_seeds(text: str) -> tuple[int, ...]:
    """Seeds from ``"0-99"``, ``"3"`` or ``"1,5,9"`` (ranges inclusive), in time linear
    in their count; ValueError for bad text, a negative seed, a reversed range, a seed
    given twice or more than ``MAX_SEEDS`` seeds."""
    spans: list[tuple[int, int]] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                first, last = part.split("-", 1)
                spans.append((int(first), int(last)))
            else:
                spans.append((int(part), int(part)))
    except ValueError as error:
        raise ValueError(f"seeds must look like 0-99 or 1,5,9; got {text!r}") from error
    if min(min(span) for span in spans) < 0:
        raise ValueError(f"seeds must be non-negative; got {text!r}")
    for first, last in spans:
        if first > last:
            raise ValueError(f"seed range {first}-{last} is reversed; did you mean {last}-{first}?")
    _check_count(sum(last - first + 1 for first, last in spans))
    seeds = [seed for first, last in spans for seed in range(first, last + 1)]
    return unique_seeds(seeds, repr(text))


def _check_count(count: int) -> None:
    if count > MAX_SEEDS:
        raise ValueError(f"{count} seeds are more than a suite may run (at most {MAX_SEEDS})")


def unique_seeds(seeds: list[int], given: str) -> tuple[int, ...]:
    """``seeds`` as a tuple; ValueError naming the smallest seed given twice (its episode
    would be run and counted twice), or for more than ``MAX_SEEDS`` seeds."""
    _check_count(len(seeds))
    if len(set(seeds)) < len(seeds):
        twice = min(seed for seed, count in Counter(seeds).items() if count > 1)
        raise ValueError(f"seed {twice} is given twice in {given}")
    return tuple(seeds)


def format_seeds(seeds: tuple[int, ...]) -> str:
    """The shortest ``parse_seeds`` text for ``seeds``: ``(0, 1, 2, 7)`` -> ``"0-2,7"``."""
    runs: list[list[int]] = []
    for seed in seeds:
        if runs and seed == runs[-1][-1] + 1:
            runs[-1].append(seed)
        else:
            runs.append([seed])
    return ",".join(str(r[0]) if len(r) == 1 else f"{r[0]}-{r[-1]}" for r in runs)


def repeated_names(suites: list[Suite]) -> list[str]:
    """The names that more than one of ``suites`` has, sorted."""
    names = [suite.name for suite in suites]
    return sorted({name for name in names if names.count(name) > 1})


def check_env_id(env_id: str) -> None:
    """ValueError naming the pkm-gym ids unless ``env_id`` is registered."""
    if env_id not in gym.registry:
        known = ", ".join(sorted(k for k in gym.registry if k.startswith("pkm_gym/")))
        raise ValueError(f"unknown env {env_id!r}; pkm-gym ids: {known}")


def ad_hoc_suite(
    env_id: str, env_kwargs_json: str, seeds: str, controllers: tuple[str, ...] = ()
) -> Suite:
    """A suite from command-line text, with a clear error for unknown ids or bad JSON."""
    check_env_id(env_id)
    try:
        kwargs = loads_json(env_kwargs_json, "--env-kwargs") if env_kwargs_json else {}
    except json.JSONDecodeError as error:
        raise ValueError(f"--env-kwargs is not valid JSON: {error}") from error
    if not isinstance(kwargs, dict):
        raise ValueError("--env-kwargs must be a JSON object")
    return Suite(env_id, kwargs, parse_seeds(seeds), controllers=controllers)


def shipped_suites() -> dict[str, Path]:
    """Name -> TOML file of every shipped suite file (``smoke``, ``default``)."""
    return {path.stem: path for path in sorted(SUITE_FILES.glob("*.toml"))}


def get_suite(name_or_path: str) -> list[Suite]:
    """The suites of a shipped suite file by name, or of a TOML file by path."""
    from .suite_toml import load_suites

    shipped = shipped_suites()
    if name_or_path in shipped:
        return load_suites(shipped[name_or_path])
    if name_or_path.endswith(".toml") or Path(name_or_path).is_file():
        return load_suites(Path(name_or_path))
    raise ValueError(f"unknown suite {name_or_path!r}; valid: {', '.join(shipped)} or a FILE.toml")
