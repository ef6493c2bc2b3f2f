"""Model features on the vision suite's image tasks: the start and goal of each image
suite's seeded task given to the model-feature env (reset options), so that image and
model features are compared on the same 100 tasks. (Image tasks are drawn with two more
conditions than model ones, marker discs apart and their rims in sight, so one seed
gives two different tasks.) Run from the repository root:
``python docs/benchmark/vision/same_tasks.py``; writes ``same_tasks.json`` beside it
(successes out of 100, per env and controller)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym

from pkm_gym import controllers
from pkm_gym.benchmarks.harness.suites import Suite, get_suite

CONTROLLERS = ("pkm", "broyden", "ibvs-exact", "ibvs-goal", "ibvs-calibrated")
IMAGE_ONLY = ("features", "on_lost", "lost_steps")


def image_suites() -> list[Suite]:
    """The image suites of ``vision`` with a model-feature twin."""
    names = {suite.name for suite in get_suite("vision")}
    return [
        suite
        for suite in get_suite("vision")
        if suite.name.startswith("image ") and f"model {suite.name.removeprefix('image ')}" in names
    ]


def successes(suite: Suite) -> dict[str, int]:
    """Controller -> tasks of ``suite`` solved with model features."""
    image = suite.make_env()
    tasks = []
    for seed in suite.seeds:
        image.reset(seed=seed)
        tasks.append((seed, image.unwrapped.data.qpos.copy(), image.unwrapped.q_goal.copy()))
    image.close()
    kwargs = {k: v for k, v in suite.env_kwargs.items() if k not in IMAGE_ONLY}
    model = gym.make(suite.env_id, privileged_info=True, **kwargs)
    solved = {}
    for name in CONTROLLERS:
        controller = controllers.make(name, model)
        solved[name] = 0
        for seed, q_init, q_goal in tasks:
            obs, info = model.reset(seed=seed, options={"q_init": q_init, "q_goal": q_goal})
            controller.reset(obs, info)
            terminated = truncated = False
            while not (terminated or truncated):
                obs, _, terminated, truncated, info = model.step(controller.act(obs, info))
            solved[name] += bool(info["is_success"])
    return solved


def main() -> None:
    results = {suite.name.removeprefix("image "): successes(suite) for suite in image_suites()}
    out = Path(__file__).with_name("same_tasks.json")
    out.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
