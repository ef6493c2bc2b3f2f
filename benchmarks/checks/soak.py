"""Soak run (not in CI): many model steps, image steps, renderer open/close cycles and
PKM episodes in one process, printing resident memory (RSS) and open file descriptors
before and after each part, so that a leak shows as growth. ``python -m
pkm_gym.benchmarks.checks.soak [--scale 0.1]``."""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import pkm_gym  # noqa: F401  (registers the ids; headless GL default)
from pkm_gym import controllers

from ..harness.episode import run_episode

PUMA = "pkm_gym/Puma560EyeToHand-v0"


def rss_mb() -> float:
    """Resident set size of this process, MB (Linux /proc)."""
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def open_fds() -> int:
    """Open file descriptors of this process (Linux /proc)."""
    return len(os.listdir("/proc/self/fd"))


def _steps(env_kwargs: dict, count: int) -> None:
    env = gym.make(PUMA, **env_kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(count):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, 6).astype(np.float32))
        if terminated or truncated:
            env.reset()
    env.close()


def _renderer_cycles(count: int) -> None:
    for i in range(count):
        env = gym.make(PUMA, features="image", n_joints=3, start_within_rad=0.5)
        env.reset(seed=i)
        env.close()


def _pkm_episodes(count: int) -> None:
    env = gym.make(PUMA, n_joints=6, start_within_rad=1.0)
    pkm = controllers.make("pkm", env)
    for seed in range(count):
        run_episode(env, pkm, seed)
    env.close()


def soak(scale: float = 1.0) -> list[dict[str, float]]:
    """Run each part and return its figures: seconds, RSS and fds before and after."""
    parts: list[tuple[str, Callable[[], None]]] = [
        ("model steps", lambda: _steps({}, int(1_000_000 * scale))),
        ("image steps", lambda: _steps({"features": "image"}, int(5_000 * scale))),
        ("renderer cycles", lambda: _renderer_cycles(int(300 * scale))),
        ("PKM episodes", lambda: _pkm_episodes(int(2_000 * scale))),
    ]
    rows = []
    for name, run in parts:
        before, fds = rss_mb(), open_fds()
        start = time.perf_counter()
        run()
        rows.append(
            {
                "part": name,
                "seconds": time.perf_counter() - start,
                "rss_before_mb": before,
                "rss_after_mb": rss_mb(),
                "fds_before": fds,
                "fds_after": open_fds(),
            }
        )
        print(
            f"{name}: {rows[-1]['seconds']:.0f} s, RSS {before:.0f} -> {rss_mb():.0f} MB, "
            f"fds {fds} -> {open_fds()}",
            flush=True,
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scale", type=float, default=1.0, help="fraction of the full counts")
    soak(parser.parse_args().scale)


if __name__ == "__main__":
    main()
