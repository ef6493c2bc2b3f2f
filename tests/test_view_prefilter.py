"""The compiled first pass of the view test rules out only candidates the numpy test
rejects, and the tasks drawn are the same with and without it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.compiled import view_prefilter
from pkm_gym.registry import robot_view_ids
from pkm_gym.tasks.task_bank import draw_tasks

pytest.importorskip("numba")
IDS = [*robot_view_ids(), "pkm_gym/Puma560TwoDof-v0", "pkm_gym/Puma560FarLandmark-v0"]


def _vector(env_id: str, **kwargs):
    return gym.make_vec(
        env_id, num_envs=2, vectorization_mode="vector_entry_point", **kwargs
    ).unwrapped


@pytest.mark.parametrize("env_id", IDS)
def test_the_compiled_pass_keeps_every_candidate_the_numpy_test_accepts(env_id) -> None:
    vec = _vector(env_id)
    spec, sensor = vec.task, vec.sensor
    low, high = spec.bounds()
    candidates = np.random.default_rng(0).uniform(low, high, (4000, len(low)))
    limits = (spec.margin_px, spec.min_depth, spec.max_depth, spec.min_camera_height)
    possible = view_prefilter.possibly_viewable(sensor, candidates, *limits)
    pixels, depths, heights = sensor.view_q(candidates)
    exact = np.all(sensor.in_image(pixels, depths, spec.margin_px), axis=1)
    exact &= np.all((depths >= spec.min_depth) & (depths <= spec.max_depth), axis=1)
    exact &= heights >= spec.min_camera_height
    np.testing.assert_array_equal(possible, exact)  # the same test, up to its 1e-6 slack
    assert exact.sum() > 0


@pytest.mark.parametrize("env_id", ["pkm_gym/Puma560EyeInHand-v0", "pkm_gym/Js10EyeToHand-v0"])
def test_the_tasks_drawn_are_the_same_without_numba(env_id, monkeypatch) -> None:
    vec = _vector(env_id, n_joints=6)
    args = (vec.task, vec.sensor, vec._sight, vec._data)
    compiled = draw_tasks(*args, np.random.default_rng(3), 20, 1.0)
    monkeypatch.setattr(view_prefilter, "_compiled", None)
    assert view_prefilter.possibly_viewable(vec.sensor, np.zeros((1, 6)), 0, 0, 1, 0) is None
    plain = draw_tasks(*args, np.random.default_rng(3), 20, 1.0)
    for mine, theirs in zip(compiled, plain, strict=True):
        np.testing.assert_array_equal(mine, theirs)
