"""The goal ghost over the arm: where the two coincide, a uniform tint, never the stripes
of z-fighting."""

from __future__ import annotations

import cv2
import gymnasium as gym
import mujoco
import numpy as np
import pytest

import pkm_gym.envs.scene_render as scene_render
from pkm_gym import overlay
from pkm_gym.rendering import scene_option

TINT = 12  # a pixel is ghost-coloured where the ghost changes a channel by more, 0-255
EDGE_PX = 2  # the silhouette is eroded by this much: its rim mixes arm and background


def _env_at(q_goal_offset: np.ndarray) -> gym.Env:
    """The 3-joint fixed-camera PUMA with its start at seed 0's and its goal there plus
    ``q_goal_offset`` (rad, all joints)."""
    env = gym.make(
        "pkm_gym/Puma560EyeToHand-v0", n_joints=3, render_mode="rgb_array", render_overlay=False
    )
    env.reset(seed=0)
    q = env.unwrapped.data.qpos.copy()
    env.reset(seed=0, options={"q_init": q, "q_goal": q + q_goal_offset})
    return env


def _silhouette(env: gym.Env, bodies: list[str]) -> np.ndarray:
    """Pixels (H, W) of the task camera where a geom of ``bodies`` is seen, eroded."""
    base = env.unwrapped
    width, height = base.image_size
    ids = [mujoco.mj_name2id(base.model, mujoco.mjtObj.mjOBJ_BODY, name) for name in bodies]
    geoms = np.flatnonzero(np.isin(base.model.geom_bodyid, ids))
    with mujoco.Renderer(base.model, height, width) as renderer:
        renderer.enable_segmentation_rendering()
        option = scene_option(base.hidden_groups)
        renderer.update_scene(base.data, camera=base.camera_name, scene_option=option)
        segments = renderer.render()
    seen = np.isin(segments[..., 0], geoms) & (segments[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
    kernel = np.ones((2 * EDGE_PX + 1, 2 * EDGE_PX + 1), np.uint8)
    return cv2.erode(seen.astype(np.uint8), kernel).astype(bool)


def striped_pixels(env: gym.Env, silhouette: np.ndarray, monkeypatch) -> int:
    """Pixels of ``silhouette`` whose right-hand neighbour, also in it, is ghost-coloured
    where they are arm-coloured or the other way round: a pixel is ghost-coloured where
    the frame with the ghost differs by more than ``TINT`` in a channel from the frame
    without it. Zero where the ghost tints the arm uniformly (or not at all)."""
    with_ghost = env.render().astype(int)
    with monkeypatch.context() as patch:
        patch.setattr(scene_render, "add_ghost", lambda *args: None)
        without = env.render().astype(int)
    tinted = np.abs(with_ghost - without).max(axis=2) > TINT
    pairs = silhouette[:, 1:] & silhouette[:, :-1]
    return int(np.count_nonzero((tinted[:, 1:] != tinted[:, :-1]) & pairs))


ARM = ["link1", "link2", "link3", "link4", "link5", "link6"]


@pytest.mark.parametrize(
    ("offset", "bodies"),
    [
        (np.zeros(6), ARM),  # the goal is the start: the ghost is the whole arm
        (np.r_[0.3, np.zeros(5)], ["link1"]),  # joint 1 turns the base cylinder in itself
    ],
    ids=["goal-is-start", "base-turned-about-its-axis"],
)
def test_the_ghost_does_not_z_fight_where_it_coincides_with_the_arm(
    offset, bodies, monkeypatch
) -> None:
    env = _env_at(offset)
    silhouette = _silhouette(env, bodies)
    assert silhouette.sum() > 1000  # the part is in view
    assert striped_pixels(env, silhouette, monkeypatch) == 0
    env.close()


def test_the_stripe_count_sees_the_z_fighting_of_a_ghost_on_the_arms_surface(monkeypatch) -> None:
    env = _env_at(np.r_[0.3, np.zeros(5)])
    monkeypatch.setattr(overlay, "GHOST_SHELL_M", 0.0)
    assert striped_pixels(env, _silhouette(env, ["link1"]), monkeypatch) > 100
    env.close()
