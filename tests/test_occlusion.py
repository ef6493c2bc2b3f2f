"""Occlusion: with on_lost="continue" a marker the detector misses keeps its last value,
the observation's mask and info say so, the episode ends only after lost_steps; the
filters, exploration and controllers use the measured rows."""

from __future__ import annotations

import cv2
import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym import controllers
from pkm_gym.benchmarks.harness.episode import run_episode
from pkm_gym.controllers.exploration import Exploration
from pkm_gym.controllers.kalman import DecoupledFeatureJacobianFilter, FeatureJacobianFilter
from pkm_gym.controllers.visibility import HiddenFeatures, common_rows
from pkm_gym.envs.observation_codec import measurement_from
from pkm_gym.envs.occlusion import LostCounter, track_partially
from pkm_gym.measurement import ServoSpec

PUMA = "pkm_gym/Puma560EyeToHand-v0"


def _image_env(**kwargs) -> gym.Env:
    return gym.make(PUMA, n_joints=6, features="image", start_within_rad=0.5, **kwargs)


def _hide_marker(env: gym.Env, index: int, hidden: bool) -> None:
    """Shrink marker ``index`` below a pixel (the detector cannot find it), or restore it."""
    model = env.unwrapped.model
    site = model.site(f"marker{index}").id
    model.site_size[site, 0] = 1e-5 if hidden else 0.02


def test_hidden_marker_keeps_its_last_value_and_is_flagged() -> None:
    env = _image_env(on_lost="continue", lost_steps=3)
    obs, info = env.reset(seed=2)
    last = info["features_px"].copy()
    assert not info["hidden"].any()
    _hide_marker(env, 2, True)
    still = np.zeros(6, np.float32)
    for step in range(3):
        obs, _, terminated, _, info = env.step(still)
        assert not terminated, f"ended after {step + 1} lost steps, limit 3"
        assert info["hidden"].tolist() == [False, False, True, False]
        np.testing.assert_array_equal(info["features_px"][2], last[2])
        mask = obs["observation"][-4:]
        assert mask.tolist() == [1.0, 1.0, 0.0, 1.0]
        assert np.all(np.isfinite(obs["observation"]))
        assert not info["is_success"]
    _, _, terminated, _, info = env.step(still)
    assert terminated and info["failure"] == "features_lost"


def test_marker_that_reappears_is_current_again() -> None:
    env = _image_env(on_lost="continue", lost_steps=5)
    env.reset(seed=2)
    _hide_marker(env, 1, True)
    _, _, _, _, info = env.step(np.full(6, 0.2, np.float32))
    assert info["hidden"][1]
    _hide_marker(env, 1, False)
    _, _, terminated, _, info = env.step(np.full(6, 0.2, np.float32))
    assert not terminated and not info["hidden"].any()
    projected, _ = env.unwrapped.sensor.project_data(env.unwrapped.data)
    assert np.max(np.abs(info["features_px"] - projected)) < 1.0  # detected, not stale


def test_on_lost_end_ends_the_episode_at_once() -> None:
    env = _image_env(on_lost="end")
    env.reset(seed=2)
    _hide_marker(env, 0, True)
    _, _, terminated, _, info = env.step(np.zeros(6, np.float32))
    assert terminated and info["failure"] == "features_lost"


def test_lost_counter_counts_consecutive_frames_per_point() -> None:
    counter = LostCounter(2, limit=2)
    assert not counter.update(np.array([True, False]))
    assert not counter.update(np.array([True, False]))
    assert counter.any_lost
    assert counter.update(np.array([True, False]))  # third frame lost: over the limit
    counter.reset()
    assert not counter.any_lost
    assert not counter.update(np.array([False, True]))


def test_visible_rows_from_the_observation_mask() -> None:
    spec = ServoSpec(3, [-1.0] * 3, [1.0] * 3, 0.05, 2, (640, 480))
    obs = {
        "achieved_goal": np.zeros(4, np.float32),
        "observation": np.array([0, 0, 0, 0, 0.5, 0.5, 0.5, 1.0, 0.0], np.float32),
    }
    info = {"features_px": np.ones((2, 2)), "goal_px": np.zeros((2, 2))}
    assert measurement_from(spec, obs, info).visible_rows.tolist() == [True, True, False, False]
    obs["observation"][-1] = 1.0
    assert measurement_from(spec, obs, info).visible_rows is None
    assert common_rows(None, None) is None
    both = common_rows(np.array([True, False]), np.array([False, False]))
    assert both.tolist() == [False, False]


def _filters(m: int = 6, n: int = 3):
    rng = np.random.default_rng(0)
    s, jacobian = rng.normal(0, 50, m), rng.normal(0, 100, (m, n))
    full = FeatureJacobianFilter(m, n, 0.01, 1000.0, 0.0)
    decoupled = DecoupledFeatureJacobianFilter(m, n, 0.01, 1000.0, 0.0)
    for kalman in (full, decoupled):
        kalman.start(s, jacobian, 1000.0)
    return full, decoupled, rng


def test_decoupled_filter_with_hidden_rows_matches_the_full_filter() -> None:
    full, decoupled, rng = _filters()
    for step in range(30):
        w = rng.normal(0, 0.05, 3)
        y = rng.normal(0, 50, 6)
        visible = None if step % 4 == 0 else rng.random(6) > 0.3
        full.update(w, y, visible)
        decoupled.update(w, y, visible)
        np.testing.assert_allclose(decoupled.features, full.features, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(decoupled.jacobian, full.jacobian, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("kind", [FeatureJacobianFilter, DecoupledFeatureJacobianFilter])
def test_a_hidden_row_is_predicted_not_corrected(kind) -> None:
    kalman = kind(4, 2, 0.01, 1000.0, 0.0)
    jacobian = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]])
    kalman.start(np.zeros(4), jacobian, 1000.0)
    w = np.array([0.1, -0.2])
    visible = np.array([True, True, False, True])
    kalman.update(w, np.full(4, 99.0), visible)
    assert kalman.features[2] == pytest.approx(jacobian[2] @ w)
    np.testing.assert_array_equal(kalman.jacobian[2], jacobian[2])
    assert kalman.features[0] > 50.0  # a measured row followed the measurement


def test_exploration_fits_a_row_from_the_moves_that_measured_it() -> None:
    truth = np.array([[10.0, 0.0, 5.0], [0.0, 20.0, 1.0], [3.0, 3.0, 3.0], [1.0, -1.0, 2.0]])
    exploration = Exploration(np.full(3, -3.0), np.full(3, 3.0), 0.05, return_to_start=False)
    q, s = np.zeros(3), np.zeros(4)
    exploration.start(s, q)
    hidden_on_second = np.array([True, True, False, False])
    for index in range(3):
        q = q + exploration.next_move()
        rows = hidden_on_second if index == 1 else None
        measured = truth @ q
        s = np.where(rows, measured, 999.0) if rows is not None else measured
        exploration.observe(s, q, rows)
    assert exploration.done
    jacobian = exploration.jacobian()
    np.testing.assert_allclose(jacobian[:2], truth[:2], atol=1e-9)
    assert exploration.unmeasured().tolist() == [False, False, True, True]
    assert np.all(np.abs(jacobian[2:]) < 1e3)  # no stale 999 px leaked into the fit


def test_hidden_features_move_with_the_jacobian() -> None:
    hidden = HiddenFeatures()
    jacobian = np.array([[2.0, 0.0], [0.0, 3.0]])
    s0 = np.array([1.0, 1.0])
    np.testing.assert_array_equal(hidden.features(s0, np.zeros(2), None, jacobian), s0)
    stale = np.array([5.0, 1.0])
    estimate = hidden.features(stale, np.array([0.5, 1.0]), np.array([True, False]), jacobian)
    np.testing.assert_allclose(estimate, [5.0, 1.0 + 3.0])


@pytest.mark.parametrize("name", ["pkm", "broyden", "ibvs-exact"])
def test_controllers_act_finitely_with_a_hidden_marker(name: str) -> None:
    env = _image_env(on_lost="continue", lost_steps=50, privileged_info=True)
    controller = controllers.make(name, env)
    obs, info = env.reset(seed=4)
    controller.reset(obs, info)
    for step in range(20):
        _hide_marker(env, 3, 5 <= step < 12)
        action = controller.act(obs, info)
        assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0)
        obs, _, terminated, _, info = env.step(action)
        assert not terminated or info["is_success"], info["failure"]
        if terminated:
            break


def _pkm_episode(seed: int, **kwargs) -> dict:
    env = gym.make(
        PUMA, n_joints=6, features="image", start_within_rad=1.0, privileged_info=True, **kwargs
    )
    # The scaled step (box_step=False): its path at seed 9 passes in front of a marker.
    return run_episode(env, controllers.make("pkm", env, box_step=False), seed)


def test_pkm_solves_a_task_that_an_occlusion_ends() -> None:
    """Seed 9: the arm passes in front of a marker on the way to the goal."""
    ended = _pkm_episode(9, on_lost="end")
    assert ended["failure"] == "features_lost"
    solved = _pkm_episode(9, on_lost="continue", lost_steps=30)
    assert solved["success"], solved["failure"]


def _frame_with_discs(centres: dict[str, tuple[int, int]]) -> np.ndarray:
    frame = np.full((480, 640, 3), 90, np.uint8)
    rgb = {"red": (255, 0, 0), "green": (0, 255, 0), "blue": (0, 0, 255)}
    for colour, centre in centres.items():
        cv2.circle(frame, centre, 6, rgb[colour], -1)
    return frame


def test_tracking_while_a_marker_is_lost_searches_only_the_window() -> None:
    colours = ("red", "green", "blue")
    frame = _frame_with_discs({"red": (100, 100), "green": (120, 110), "blue": (560, 420)})
    previous = np.array([[100.0, 100.0], [120.0, 110.0], [110.0, 120.0]])  # blue: stale
    lost = np.array([False, False, True])
    found = track_partially(frame, previous, lost, colours)
    assert found.visible.tolist() == [True, True, False]  # far from the hand: not searched
    np.testing.assert_allclose(found.centroids[0], [100.5, 100.5], atol=0.6)
    # A marker seen last frame and missing from the window: the whole frame is searched.
    seen = track_partially(frame, previous, np.zeros(3, bool), colours)
    assert seen.visible.all()
