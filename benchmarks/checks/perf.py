"""Throughput, measured side by side in one process: the bare kinematics-and-projection
loop (the physical limit of a model-feature step), pkm-gym's env.step in its modes,
Gymnasium's Reacher-v5, a bare MuJoCo render, the PKM controller's act() and
gym.make_vec (sync, async and the native vector env, also as training sees it: 1,024
arms with staggered episode clocks and autoreset, ``benchmarks/checks/staggered.py``, and the
same step with no arm finishing). Repetitions are interleaved so that load on the
machine hits every case alike; figures are medians over the repetitions."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from tqdm import tqdm

import pkm_gym  # noqa: F401  (registers the envs, sets the GL default)
from pkm_gym import controllers
from pkm_gym.files.atomic_files import write_text_atomic
from pkm_gym.rendering import open_renderer, scene_option, set_render_quality
from pkm_gym.sensor import Sensor

from ..harness.harness import machine_description
from .staggered import staggered_runner, still_runner

PUMA = "pkm_gym/Puma560EyeToHand-v0"
PUMA_EYE_IN_HAND = "pkm_gym/Puma560EyeInHand-v0"
# A case runs ``steps`` units and returns seconds per timed part (usually one: "step").
Runner = Callable[[int], dict[str, float]]

TARGETS = {
    # name: (numerator case, denominator case, target: ratio of rates at least, meaning)
    "env_vs_bare": ("env_step", "bare_loop", 0.5, "env.step rate / bare loop rate"),
    "env_vs_reacher": ("env_step", "reacher", 1.2, "env.step rate / Reacher-v5 rate"),
    "image_vs_render": (
        "image_step",
        "bare_render",
        1 / 1.25,
        "image env.step rate / bare render rate (a step at most 1.25 renders)",
    ),
    "native_vs_reacher": (
        "native_1024",
        "reacher",
        30.0,
        "native vector env rate, 1024 arms / Reacher-v5 rate",
    ),
    "staggered_vs_reacher": (
        "native_1024_staggered",
        "reacher",
        40.0,
        "native vector env, 1024 arms, staggered autoreset / Reacher-v5 rate",
    ),
    "staggered_eye_in_hand_vs_reacher": (
        "native_1024_staggered_eye_in_hand",
        "reacher",
        40.0,
        "the same, eye-in-hand / Reacher-v5 rate (the bar of the default eye-to-hand)",
    ),
    "still_vs_reacher": (
        "native_1024_still",
        "reacher",
        60.0,
        "native vector env, 1024 arms, no arm finishing / Reacher-v5 rate",
    ),
    "native_vs_async": (
        "native_1024",
        "vec_2",
        100.0,
        "native vector env rate, 1024 arms / gym.make_vec async rate (2 workers)",
    ),
    "pkm_act_vs_step": (
        "pkm_act",
        "pkm_step",
        0.5,
        "PKM act rate / env.step rate (an act at most 2 steps)",
    ),
}


def _alternating_actions(n_joints: int) -> list[np.ndarray]:
    """Small actions back and forth: the arm stays where its features are in view."""
    rng = np.random.default_rng(0)
    return [(rng.uniform(-0.2, 0.2, n_joints)).astype(np.float32) * (-1) ** i for i in range(64)]


def _env_runner(env: gym.Env, actions: list[np.ndarray] | None = None) -> Runner:
    """env.step over ``actions`` in turn (default: ``_alternating_actions``), resetting
    when an episode ends; reset with seed 0 first."""
    env.reset(seed=0)
    actions = actions or _alternating_actions(env.action_space.shape[0])

    def run(steps: int) -> dict[str, float]:
        start = time.perf_counter()
        for i in range(steps):
            _, _, terminated, truncated, _ = env.step(actions[i % 64])
            if terminated or truncated:
                env.reset()
        return {"step": time.perf_counter() - start}

    return run


def bare_loop() -> Runner:
    """Set qpos, mj_kinematics, project the four marker sites (the sensor's numpy path)."""
    sensor = Sensor.for_view("puma560", "eye_to_hand", (640, 480))
    model = sensor.model
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    sensor.fix_camera(data)
    qs = [np.full(6, 0.01 * (-1) ** i) for i in range(64)]

    def run(steps: int) -> dict[str, float]:
        start = time.perf_counter()
        for i in range(steps):
            data.qpos[:] = qs[i % 64]
            mujoco.mj_kinematics(model, data)
            sensor.project_data(data)
        return {"step": time.perf_counter() - start}

    return run


def bare_render(size: tuple[int, int] = (640, 480)) -> Runner:
    """``mujoco.Renderer.render()`` of the fixed camera, as the image env renders it."""
    env = gym.make(PUMA, features="image", image_size=size).unwrapped
    env.reset(seed=0)
    set_render_quality(env.model, video=False)
    renderer = open_renderer(env.model, *size)
    option = scene_option(env.hidden_groups)

    def run(steps: int) -> dict[str, float]:
        start = time.perf_counter()
        for _ in range(steps):
            renderer.update_scene(env.data, camera="fixed_cam", scene_option=option)
            renderer.render()
        return {"step": time.perf_counter() - start}

    return run


def pkm_loop() -> Runner:
    """The PKM controller driving the env: act() and env.step timed apart."""
    env = gym.make(PUMA, start_within_rad=1.0, terminate_on_success=False)
    controller = controllers.make("pkm", env)
    obs, info = env.reset(seed=1)
    controller.reset(obs, info)
    state = {"obs": obs, "info": info}

    def run(steps: int) -> dict[str, float]:
        acting = stepping = 0.0
        obs, info = state["obs"], state["info"]
        for _ in range(steps):
            start = time.perf_counter()
            action = controller.act(obs, info)
            middle = time.perf_counter()
            obs, _, terminated, truncated, info = env.step(action)
            acting += middle - start
            stepping += time.perf_counter() - middle
            if terminated or truncated:
                obs, info = env.reset(seed=1)
                controller.reset(obs, info)
        state["obs"], state["info"] = obs, info
        return {"act": acting, "step": stepping}

    return run


def vector_runner(num_envs: int, mode: str = "async") -> Runner:
    """``gym.make_vec`` of the 6-joint PUMA (``mode``: "async", "sync" or
    "vector_entry_point", the native vector env); a unit is one arm's env step. A
    repetition runs at least one batch step; its time is scaled to ``steps`` units."""
    envs = gym.make_vec(PUMA, num_envs=num_envs, vectorization_mode=mode)
    envs.reset(seed=0)
    actions = [np.stack([a] * num_envs) for a in _alternating_actions(6)]

    def run(steps: int) -> dict[str, float]:
        batches = max(1, steps // num_envs)
        start = time.perf_counter()
        for i in range(batches):
            envs.step(actions[i % 64])
        return {"step": (time.perf_counter() - start) * steps / (batches * num_envs)}

    return run


@dataclass(frozen=True)
class Case:
    name: str
    description: str
    make: Callable[[], Runner]
    steps: int  # units per repetition (full mode)
    part: str = "step"


def cases(quick: bool = False) -> list[Case]:
    """Every case; ``quick`` shortens the staggered warm-up (20-step episodes)."""
    limit = {"max_episode_steps": 20} if quick else {}
    return [
        Case("bare_loop", "bare loop: qpos, mj_kinematics, numpy projection", bare_loop, 20000),
        Case(
            "env_step",
            "env.step, model features, 6 joints, gym.make",
            lambda: _env_runner(gym.make(PUMA)),
            20000,
        ),
        Case(
            "env_step_unwrapped",
            "the same, unwrapped",
            lambda: _env_runner(gym.make(PUMA).unwrapped),
            20000,
        ),
        Case(
            "env_step_privileged",
            "the same with privileged_info=True",
            lambda: _env_runner(gym.make(PUMA, privileged_info=True)),
            5000,
        ),
        Case(
            "env_step_position",
            "env.step, position control (dynamics)",
            lambda: _env_runner(gym.make(PUMA, control="position")),
            5000,
        ),
        Case("reacher", "Gymnasium Reacher-v5 env.step, random actions", lambda: _reacher(), 20000),
        Case(
            "image_step",
            "env.step, image features, 640x480",
            lambda: _env_runner(gym.make(PUMA, features="image")),
            300,
        ),
        Case("bare_render", "mujoco.Renderer.render(), same camera and size", bare_render, 300),
        Case("pkm_act", "PKM controller act()", pkm_loop, 5000, "act"),
        Case("pkm_step", "env.step in the same PKM loop", pkm_loop, 5000, "step"),
        Case("vec_1", "gym.make_vec async, 1 worker (env steps)", lambda: vector_runner(1), 4000),
        Case("vec_2", "gym.make_vec async, 2 workers (env steps)", lambda: vector_runner(2), 4000),
        Case(
            "vec_sync_64",
            "gym.make_vec sync, 64 envs (arm steps)",
            lambda: vector_runner(64, "sync"),
            6400,
        ),
        *(
            Case(
                f"native_{n}",
                f"native vector env, {n} arms (arm steps)",
                lambda n=n: vector_runner(n, "vector_entry_point"),
                steps,
            )
            for n, steps in ((1, 4000), (64, 32_000), (1024, 102_400), (8192, 163_840))
        ),
        Case(
            "native_1024_staggered",
            "native vector env, 1024 arms, staggered clocks, autoreset (arm steps)",
            lambda: staggered_runner(PUMA, 1024, **limit),
            102_400,
        ),
        Case(
            "native_1024_staggered_eye_in_hand",
            "the same, eye-in-hand (arm steps)",
            lambda: staggered_runner(PUMA_EYE_IN_HAND, 1024, **limit),
            102_400,
        ),
        Case(
            "native_1024_still",
            "native vector env, 1024 arms, no arm finishing (arm steps)",
            lambda: still_runner(PUMA, 1024),
            102_400,
        ),
    ]


def _reacher() -> Runner:
    env = gym.make("Reacher-v5")
    env.action_space.seed(0)
    return _env_runner(env, [env.action_space.sample() for _ in range(64)])


def measure(
    quick: bool = False,
    repeats: int | None = None,
    progress: bool = True,
    only: list[str] | None = None,
) -> dict[str, Any]:
    """Run every case (or those named in ``only``): warm-up, then ``repeats``
    interleaved rounds. Returns the JSON-able result: per case the median rate
    (units/s) and per-round rates, and the target ratios (of the cases run) with
    whether each is met."""
    repeats = repeats or (2 if quick else 5)
    scale = 0.05 if quick else 1.0
    chosen = cases(quick)
    if only is not None:
        names = [case.name for case in chosen]
        unknown = sorted(set(only) - set(names))
        if unknown:
            raise ValueError(f"unknown perf cases {unknown}; the cases: {', '.join(names)}")
        chosen = [case for case in chosen if case.name in only]
    runners: dict[str, Runner] = {}
    shared: dict[Callable, Runner] = {}
    for case in chosen:
        if case.make is pkm_loop:  # act and step come from one loop
            shared.setdefault(pkm_loop, pkm_loop())
            runners[case.name] = shared[pkm_loop]
        else:
            runners[case.name] = case.make()
    rates: dict[str, list[float]] = {case.name: [] for case in chosen}
    bar = tqdm(total=repeats * len(chosen), desc="perf", disable=not progress)
    for case in chosen:  # warm-up
        runners[case.name](max(2, int(case.steps * scale) // 10))
    for _ in range(repeats):
        for case in chosen:
            steps = max(4, int(case.steps * scale)) // 2 * 2
            seconds = runners[case.name](steps)[case.part]
            rates[case.name].append(steps / seconds)
            bar.update()
    bar.close()
    result: dict[str, Any] = {
        "machine": machine_description(),
        "quick": quick,
        "repeats": repeats,
        "cases": {
            case.name: {
                "description": case.description,
                "rate_per_s": float(np.median(rates[case.name])),
                "us_per_unit": 1e6 / float(np.median(rates[case.name])),
                "rates_per_s": rates[case.name],
            }
            for case in chosen
        },
    }
    result["targets"] = {}
    for name, (top, bottom, target, meaning) in TARGETS.items():
        if top not in result["cases"] or bottom not in result["cases"]:
            continue
        value = result["cases"][top]["rate_per_s"] / result["cases"][bottom]["rate_per_s"]
        result["targets"][name] = {
            "ratio": value,
            "target": target,
            "met": bool(value >= target),
            "meaning": meaning,
        }
    return result


def table(result: dict[str, Any]) -> str:
    """Markdown tables of the cases and the target ratios."""
    lines = ["| case | rate (/s) | us per unit |", "|---|---|---|"]
    for case in result["cases"].values():
        lines.append(
            f"| {case['description']} | {case['rate_per_s']:,.0f} | {case['us_per_unit']:.1f} |"
        )
    lines += ["", "| target | ratio | needed | met |", "|---|---|---|---|"]
    for target in result["targets"].values():
        lines.append(
            f"| {target['meaning']} | {target['ratio']:.2f} | >= {target['target']:.2f} | "
            f"{'yes' if target['met'] else 'no'} |"
        )
    return "\n".join(lines) + "\n"


def run_perf(
    out: Path,
    quick: bool = False,
    progress: bool = True,
    only: list[str] | None = None,
    repeats: int | None = None,
) -> dict[str, Any]:
    """Measure (the cases of ``only``, or all), write the JSON to ``out`` and return
    the result."""
    result = measure(quick, repeats, progress=progress, only=only)
    write_text_atomic(out, json.dumps(result, indent=2) + "\n")
    return result
