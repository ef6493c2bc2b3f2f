"""A process forked after its parent opened an EGL context refuses to open another (it
could hang there) and says to use 'spawn'; spawned async workers render."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

PROBE = """
import sys
import gymnasium as gym
import pkm_gym
env = gym.make("pkm_gym/Puma560EyeToHand-v0", features="image", n_joints=3)
env.reset(seed=0)  # the parent renders once
context = sys.argv[1]
kwargs = {} if context == "fork" else {"vector_kwargs": {"context": context}}
envs = gym.make_vec("pkm_gym/Puma560EyeToHand-v0", num_envs=1, vectorization_mode="async",
                    features="image", n_joints=3, **kwargs)
try:
    obs, info = envs.reset(seed=0)
    print("rendered", info["rms_px"][0] > 0)
except Exception as error:
    print("refused", type(error).__name__, error)
envs.close()
"""


@pytest.mark.skipif(os.environ.get("MUJOCO_GL", "egl") != "egl", reason="EGL only")
@pytest.mark.parametrize("context", ["fork", "spawn"])
def test_async_image_workers_refuse_a_forked_gl_context_or_render(context: str) -> None:
    result = subprocess.run(
        [sys.executable, "-c", PROBE, context],
        capture_output=True,
        text=True,
        timeout=240,
        env={**os.environ, "MUJOCO_GL": "egl"},
    )
    out = result.stdout.strip().splitlines()[-1]
    if context == "fork":
        assert out.startswith("refused") and "spawn" in out, result.stdout + result.stderr
    else:
        assert out == "rendered True", result.stdout + result.stderr
