"""Where the single env's step spends its time, and its rate beside Reacher-v5 in CPU time.

``python -m pkm_gym.benchmarks.checks.step_parts`` prints, for ``gym.make`` of the 6-joint
eye-to-hand PUMA (model features), the CPU time (us) per call of each part of
``PKMEnv.step``, each timed alone on an env mid-episode, beside the whole step
(unwrapped and through ``gym.make``) and a reset; then Reacher-v5 against the env in
blocks of 1,000 steps interleaved, resets included, with perf's small alternating
actions and with uniform random ones. CPU time (``time.process_time``) leaves out the
time other jobs on a shared machine hold the core; figures are medians over rounds."""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import gymnasium as gym
import mujoco
import numpy as np

import pkm_gym  # noqa: F401  (registers the envs)
from pkm_gym.measurement import commanded_angles_one

from .perf import PUMA, _env_runner, _reacher


def part_timers(env: gym.Env) -> dict[str, tuple[Callable[[], object], int]]:
    """Each part of the step (and the whole, and a reset) as a call and the steps one
    call stands for. ``env`` comes from ``gym.make`` and has been reset."""
    e = env.unwrapped
    n = e.n_joints
    act, zero = np.full(n, 0.1, np.float32), np.zeros(n, np.float32)
    values = e._action_values(zero)

    def command() -> None:
        limited, _ = commanded_angles_one(
            e.data.qpos[:n].tolist(), values, e.max_step, e._active_low, e._active_high
        )
        e.data.qpos[:n] = limited

    features, visible, _ = e._features(e.data)
    q = e.data.qpos[:n].tolist()
    obs = e._observation(q)
    rms = e.reward_fn.rms_px_one(obs["achieved_goal"], e._desired32)

    def wrapped() -> None:
        env.step(act)
        env.step(-act)
        if env._elapsed_steps > 150:  # no truncation inside the timing: resets apart
            env._elapsed_steps = 0

    return {
        "action checks": (lambda: e._action_values(zero), 1),
        "commanded joint angles, written to qpos": (command, 1),
        "MuJoCo kinematics": (lambda: mujoco.mj_kinematics(e.model, e.data), 1),
        "projection": (lambda: e.sensor.pixels_data(e.data), 1),
        "projection with the depth, noise and in-image checks": (
            lambda: e._features(e.data),
            1,
        ),
        "normalised features": (lambda: e._set_features(features, visible), 1),
        "observation dict": (lambda: e._observation(q), 1),
        "RMS error": (lambda: e.reward_fn.rms_px_one(obs["achieved_goal"], e._desired32), 1),
        "info dict": (lambda: e._info(None, False, rms), 1),
        "reward": (lambda: e.reward_fn.from_rms_one(rms), 1),
        "whole step, unwrapped": (lambda: (e.step(act), e.step(-act)), 2),
        "whole step through gym.make, no reset": (wrapped, 2),
        "reset": (env.reset, 1),
    }


def measure_parts(rounds: int = 5) -> dict[str, list[float]]:
    """CPU time per step (us) of each part, per round (rounds interleaved)."""
    env = gym.make(PUMA)
    env.reset(seed=0)
    timers = part_timers(env)
    times: dict[str, list[float]] = {name: [] for name in timers}
    for _ in range(rounds):
        for name, (call, steps) in timers.items():
            calls = 100 if name == "reset" else 20_000 // steps
            start = time.process_time()
            for _ in range(calls):
                call()
            times[name].append((time.process_time() - start) / (calls * steps) * 1e6)
            if name == "reset":
                env.reset(seed=0)  # the parts run mid-episode, after a few steps
                for _ in range(3):
                    env.step(np.full(env.unwrapped.n_joints, 0.1, np.float32))
    return times


def reacher_ratio(random_actions: bool, blocks: int = 40) -> tuple[float, float, float]:
    """CPU time per step (us) of the env and of Reacher-v5, resets included, in
    interleaved blocks of 1,000 steps, and the ratio of their totals (Reacher / env)."""
    env = gym.make(PUMA)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(64)] if random_actions else None
    runners = {"env": _env_runner(env, actions), "reacher": _reacher()}
    spent: dict[str, list[float]] = {name: [] for name in runners}
    for run in runners.values():
        run(2000)
    for block in range(blocks):
        order = list(runners.items())
        for name, run in order if block % 2 == 0 else order[::-1]:
            start = time.process_time()
            run(1000)
            spent[name].append((time.process_time() - start) / 1000 * 1e6)
    env_us, reacher_us = np.array(spent["env"]), np.array(spent["reacher"])
    return float(np.median(env_us)), float(np.median(reacher_us)), reacher_us.sum() / env_us.sum()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds of the parts")
    parser.add_argument("--blocks", type=int, default=40, help="1,000-step blocks per env")
    args = parser.parse_args()
    load = " ".join(f"{value:.2f}" for value in os.getloadavg())
    times = measure_parts(args.rounds)
    print(f"CPU time per call, us (median, range over {args.rounds} rounds; load {load})")
    print("| part | us | range |\n|---|---|---|")
    for name, values in times.items():
        print(f"| {name} | {np.median(values):.1f} | {min(values):.1f}-{max(values):.1f} |")
    print(f"| reset, per step (one every 200 steps) | {np.median(times['reset']) / 200:.1f} | |")
    for random_actions in (False, True):
        env_us, reacher_us, ratio = reacher_ratio(random_actions, args.blocks)
        kind = "random actions" if random_actions else "perf's actions"
        print(
            f"{kind}: env {env_us:.1f} us, Reacher-v5 {reacher_us:.1f} us a step, "
            f"env rate / Reacher-v5 rate {ratio:.2f}"
        )


if __name__ == "__main__":
    main()
