"""Offscreen rendering: the GL backend default, render quality presets, one camera frame.

Importing ``pkm_gym`` sets ``MUJOCO_GL=egl`` on Linux when no display is set and the user
has not chosen a backend, so frames render headless (on the CPU through Mesa if no GPU).
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import mujoco
    import numpy as np


#: Set in a process forked from one that had opened a GL context: with EGL a new context
#: there can hang (the parent's driver state is copied half-initialised).
_forked_after_gl = False
_gl_opened = False


def _after_fork_in_child() -> None:
    global _forked_after_gl
    _forked_after_gl = _forked_after_gl or _gl_opened


os.register_at_fork(after_in_child=_after_fork_in_child)


def default_gl_backend() -> None:
    """Choose EGL for MuJoCo on a Linux machine with no display, unless MUJOCO_GL is set.

    Must run before ``mujoco`` is first imported to take effect."""
    if sys.platform.startswith("linux") and "MUJOCO_GL" not in os.environ:
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            os.environ["MUJOCO_GL"] = "egl"
            os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def set_render_quality(model: mujoco.MjModel, video: bool) -> None:
    """Feature frames (``video=False``): no shadows, no multisampling, so every marker
    pixel has its flat colour and a frame costs a few ms on the CPU. Video frames:
    shadows from the key light and 4x multisampling. Multisampling takes effect only
    for a renderer created after this call; shadows take effect at once."""
    model.light_castshadow[:] = 0
    if video:
        model.light_castshadow[0] = 1
    model.vis.quality.offsamples = 4 if video else 0


def render_frame(
    renderer: mujoco.Renderer,
    data: mujoco.MjData,
    camera: str,
    hidden_groups: tuple[int, ...] = (),
) -> np.ndarray:
    """RGB uint8 frame (H, W, 3) from ``camera`` with ``scene_option(hidden_groups)``."""
    renderer.update_scene(data, camera=camera, scene_option=scene_option(hidden_groups))
    return renderer.render()


def scene_option(hidden_groups: tuple[int, ...] = ()) -> mujoco.MjvOption:
    """Visual options showing every geom/site group (MuJoCo hides groups 3-5 by default)
    except those in ``hidden_groups``."""
    import mujoco

    option = mujoco.MjvOption()
    option.geomgroup[:] = 1
    option.sitegroup[:] = 1
    for group in hidden_groups:
        option.geomgroup[group] = 0
        option.sitegroup[group] = 0
    return option


def open_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer`` of width x height px, or a RuntimeError that says how to get
    a headless GL context when none can be made."""
    import mujoco

    global _gl_opened
    if _forked_after_gl and os.environ.get("MUJOCO_GL") == "egl":
        raise RuntimeError(
            "this process was forked from one that had opened an EGL context, and a new "
            "context can hang here: start workers with 'spawn', e.g. gym.make_vec(..., "
            "vectorization_mode='async', vector_kwargs={'context': 'spawn'})"
        )
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as error:  # MuJoCo raises its own FatalError or a GL library's error
        raise RuntimeError(
            f"MuJoCo could not open a GL context ({error}). With no display, set "
            "MUJOCO_GL=egl (or osmesa) before mujoco is first imported; importing pkm_gym "
            "before mujoco does this for you."
        ) from error
    _gl_opened = True
    return renderer
