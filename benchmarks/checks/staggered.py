"""The native vector env as training sees it: many arms whose episodes end at different
times, so that autoresets (and their task sampling) come at their long-run rate.

``staggered_vector`` makes the batch, cuts each arm's first episode at a random step
(a masked reset at that step) during a warm-up of ``max_episode_steps`` random actions
and runs as many again, so that the arms' episode clocks are spread as after long
training. ``staggered_runner`` then times batch steps of random actions (next-step
autoreset) and ``still_runner`` the same step with no arm ever finishing (small actions
back and forth, no time limit): the step without autoreset. ``profile_staggered`` is a
cProfile of the staggered step with the share of task sampling at autoreset.

``python -m pkm_gym.benchmarks.checks.staggered`` prints, for each camera, arm-steps/s with and
without autoreset beside one Gymnasium Reacher-v5 env (repetitions interleaved) and the
profile.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import pkm_gym  # noqa: F401  (registers the envs)

# A runner takes a count of arm steps and returns seconds per timed part ("step").
Runner = Callable[[int], dict[str, float]]
IDS = {
    "eye_to_hand": "pkm_gym/Puma560EyeToHand-v0",
    "eye_in_hand": "pkm_gym/Puma560EyeInHand-v0",
}
STILL_STEPS = 10**9  # the still case's time limit: no arm is ever truncated
#: Functions whose share of the staggered step the profile reports: (module file end,
#: function name, what it is).
PROFILED = (
    ("vector_env.py", "_new_tasks", "autoreset: new tasks of the finished arms"),
    ("tasks/task_bank.py", "draw_tasks", "bank refills: tasks drawn in bulk"),
    ("tasks/batch_sampling.py", "sample_task_batch", "task sampling (goals and starts)"),
    ("tasks/batch_sampling.py", "sample_viewable_batch", "the sampling loop over rounds"),
    ("tasks/sight.py", "unoccluded", "line of sight: one mj_ray per point"),
    ("tasks/sight.py", "unoccluded_batch", "line of sight, batched (pkm_gym.tasks.line_of_sight)"),
    ("compiled/view_prefilter.py", "possibly_viewable", "compiled first pass of the view test"),
    ("tasks/sight.py", "pose", "mj_kinematics for a candidate's line of sight"),
    ("sensor.py", "view_q", "batched chain and projection (every call)"),
    ("compiled/step.py", "project", "compiled chain and projection (pkm_gym.compiled.step)"),
    ("compiled/step.py", "measure", "compiled noise, visibility and failures"),
    ("compiled/step.py", "observe", "compiled observation, RMS error and reward"),
    ("compiled/step.py", "command", "compiled commanded joints"),
    ("vector_env.py", "_observe", "observation and info dicts (the kernel within)"),
    ("vector_env.py", "_with_masks", "info masks"),
)


def _vector(env_id: str, num_envs: int, **kwargs: Any) -> gym.vector.VectorEnv:
    return gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )


def _random_batches(env: gym.vector.VectorEnv, seed: int, count: int = 64) -> list[np.ndarray]:
    """``count`` batches of uniform random actions in the action space, seeded."""
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    return [rng.uniform(low, high).astype(np.float32) for _ in range(count)]


def staggered_vector(
    env_id: str, num_envs: int, seed: int = 0, **kwargs: Any
) -> tuple[gym.vector.VectorEnv, list[np.ndarray]]:
    """The native vector env of ``env_id`` after a warm-up that staggers its episode
    clocks: reset(seed), then ``max_episode_steps`` steps of random actions in which
    each arm's first episode is cut (a masked reset) at a random step, and as many
    again. Returns the env and the random action batches it steps with."""
    env = _vector(env_id, num_envs, **kwargs)
    limit = env.unwrapped.max_episode_steps
    env.reset(seed=seed)
    actions = _random_batches(env, seed)
    cuts = np.random.default_rng(seed).integers(0, limit, num_envs)
    for step in range(2 * limit):
        cut = cuts == step
        if cut.any():
            env.reset(options={"reset_mask": cut})
        env.step(actions[step % len(actions)])
    return env, actions


def _batched(env: gym.vector.VectorEnv, actions: list[np.ndarray], counts: list[int]) -> Runner:
    """Times batch steps over ``actions``; a repetition runs at least one batch step and
    its time is scaled to ``steps`` arm steps. ``counts`` collects the resets seen."""
    num_envs = env.num_envs
    state = {"i": 0}

    def run(steps: int) -> dict[str, float]:
        batches = max(1, steps // num_envs)
        resets = 0
        start = time.perf_counter()
        for _ in range(batches):
            _, _, terminated, truncated, _ = env.step(actions[state["i"] % len(actions)])
            resets += int(np.count_nonzero(terminated | truncated))
            state["i"] += 1
        seconds = time.perf_counter() - start
        counts.extend([resets, batches * num_envs])
        return {"step": seconds * steps / (batches * num_envs)}

    return run


def staggered_runner(
    env_id: str, num_envs: int = 1024, counts: list[int] | None = None, **kwargs: Any
) -> Runner:
    """Arm steps of the staggered batch (random actions, next-step autoreset); the
    episodes that end go into ``counts`` as (ended, arm steps) pairs."""
    env, actions = staggered_vector(env_id, num_envs, **kwargs)
    return _batched(env, actions, [] if counts is None else counts)


def still_runner(
    env_id: str, num_envs: int = 1024, counts: list[int] | None = None, **kwargs: Any
) -> Runner:
    """Arm steps of a batch whose arms never finish: small actions back and forth about
    each start and no time limit (the step without autoreset)."""
    env = _vector(env_id, num_envs, max_episode_steps=STILL_STEPS, **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    step = rng.uniform(-0.05, 0.05, env.action_space.shape).astype(np.float32)
    return _batched(env, [step, -step], [] if counts is None else counts)


def reacher_runner() -> Runner:
    """One Gymnasium Reacher-v5 env, random actions, reset at each episode's end."""
    env = gym.make("Reacher-v5")
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(64)]

    def run(steps: int) -> dict[str, float]:
        start = time.perf_counter()
        for i in range(steps):
            _, _, terminated, truncated, _ = env.step(actions[i % 64])
            if terminated or truncated:
                env.reset()
        return {"step": time.perf_counter() - start}

    return run


def profile_staggered(
    env_id: str, num_envs: int = 1024, batches: int = 200, **kwargs: Any
) -> dict[str, Any]:
    """cProfile of ``batches`` staggered batch steps: total seconds, and per function
    of ``PROFILED`` its calls, cumulative seconds and share of the total."""
    env, actions = staggered_vector(env_id, num_envs, **kwargs)
    profiler = cProfile.Profile()
    resets = 0
    profiler.enable()
    start = time.perf_counter()
    for i in range(batches):
        _, _, terminated, truncated, _ = env.step(actions[i % len(actions)])
        resets += int(np.count_nonzero(terminated | truncated))
    total = time.perf_counter() - start
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # (file, line, name) -> (cc, nc, tt, ct, callers)
    rows = []
    for suffix, name, meaning in PROFILED:
        calls = seconds = own = 0.0
        for (path, _, function), (_, ncalls, tottime, cumtime, _) in stats.items():
            if function == name and path.endswith(suffix):
                calls, seconds, own = calls + ncalls, seconds + cumtime, own + tottime
        rows.append(
            {
                "function": f"{suffix[:-3]}.{name}",
                "meaning": meaning,
                "calls_per_step": calls / batches,
                "share": seconds / total,
                "own_share": own / total,
            }
        )
    return {
        "env_id": env_id,
        "num_envs": num_envs,
        "batches": batches,
        "seconds": total,
        "resets_per_arm_step": resets / (batches * num_envs),
        "functions": rows,
    }


def profile_table(profile: dict[str, Any]) -> str:
    """Markdown table of a ``profile_staggered`` result."""
    lines = [
        f"{profile['env_id']}, {profile['num_envs']} arms, {profile['batches']} steps in "
        f"{profile['seconds']:.2f} s under cProfile, "
        f"{profile['resets_per_arm_step']:.4f} resets per arm step",
        "",
        "| function | calls per step | share of the step | own time |",
        "|---|---|---|---|",
    ]
    for row in profile["functions"]:
        if row["calls_per_step"] == 0:
            continue
        lines.append(
            f"| `{row['function']}` ({row['meaning']}) | {row['calls_per_step']:.1f} | "
            f"{100 * row['share']:.0f} % | {100 * row['own_share']:.0f} % |"
        )
    return "\n".join(lines) + "\n"


def compare(num_envs: int, repeats: int, arm_steps: int) -> dict[str, Any]:
    """Interleaved repetitions of the staggered and still cases of each camera and of
    Reacher-v5: rates (arm steps/s) per repetition, resets per arm step, ratios."""
    counts: dict[str, list[int]] = {}
    runners: dict[str, tuple[Runner, int]] = {"reacher": (reacher_runner(), 20_000)}
    for camera, env_id in IDS.items():
        for kind, make in (("staggered", staggered_runner), ("still", still_runner)):
            name = f"{camera}_{kind}"
            counts[name] = []
            runners[name] = (make(env_id, num_envs, counts[name]), arm_steps)
    for runner, steps in runners.values():  # warm-up
        runner(max(1, steps // 10))
    for name in counts:
        counts[name].clear()
    rates: dict[str, list[float]] = {name: [] for name in runners}
    for _ in range(repeats):
        for name, (runner, steps) in runners.items():
            rates[name].append(steps / runner(steps)["step"])
    result: dict[str, Any] = {"load_average": os.getloadavg(), "cases": {}}
    for name, values in rates.items():
        entry: dict[str, Any] = {"rates_per_s": values, "median_per_s": float(np.median(values))}
        if name in counts:
            ended, steps = sum(counts[name][::2]), sum(counts[name][1::2])
            entry["resets_per_arm_step"] = ended / steps
            entry["ratio_to_reacher"] = [
                v / r for v, r in zip(values, rates["reacher"], strict=True)
            ]
        result["cases"][name] = entry
    return result


def compare_table(result: dict[str, Any]) -> str:
    """Markdown table of a ``compare`` result."""
    lines = [
        "| case | arm-steps/s (median; min-max) | x Reacher-v5 (median; min-max) | resets per "
        "arm step |",
        "|---|---|---|---|",
    ]
    for name, entry in result["cases"].items():
        rates = entry["rates_per_s"]
        ratios = entry.get("ratio_to_reacher")
        ratio_text = (
            f"{np.median(ratios):.1f} ({min(ratios):.1f}-{max(ratios):.1f})" if ratios else "1"
        )
        resets = f"{entry['resets_per_arm_step']:.4f}" if "resets_per_arm_step" in entry else ""
        lines.append(
            f"| {name} | {np.median(rates):,.0f} ({min(rates):,.0f}-{max(rates):,.0f}) | "
            f"{ratio_text} | {resets} |"
        )
    load = ", ".join(f"{value:.2f}" for value in result["load_average"])
    return "\n".join(lines) + f"\n\nload average (1, 5, 15 min) at the end: {load}\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-envs", type=int, default=1024, help="arms per batch")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repetitions")
    parser.add_argument("--arm-steps", type=int, default=102_400, help="arm steps per repetition")
    parser.add_argument("--profile-steps", type=int, default=200, help="batch steps profiled")
    parser.add_argument("--no-profile", action="store_true", help="skip the profile")
    args = parser.parse_args(argv)
    print(compare_table(compare(args.num_envs, args.repeats, args.arm_steps)))
    if not args.no_profile:
        for env_id in IDS.values():
            print(profile_table(profile_staggered(env_id, args.num_envs, args.profile_steps)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
