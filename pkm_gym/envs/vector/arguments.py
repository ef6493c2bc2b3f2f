"""The vector env's own arguments, checked as Gymnasium checks them (``num_envs``,
``max_episode_steps``, ``autoreset_mode``, ``compiled``), and the single env's options
that it cannot batch."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from pkm_gym.compiled import step as compiled_step
from pkm_gym.envs.options import EnvOptions

#: Options the batch cannot honour, each with the value it needs.
UNBATCHED = {
    "features": "model",
    "control": "kinematic",
    "render_mode": None,
    "image_obs": False,
    "camera_jitter_m": 0.0,
    "camera_jitter_rad": 0.0,
    "random_camera": False,
    "pose_observable": False,
    "camera_error_m": 0.0,
    "camera_error_deg": 0.0,
    "focal_error_pct": 0.0,
}


def positive_int(name: str, value: Any, note: str) -> int:
    """``value`` as an int when it is an integer >= 1 (a numpy integer too); ValueError
    naming ``name`` otherwise (a bool, a float such as 2.0, 0, a negative)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name}={value!r} is not valid: must be an integer >= 1{note}")
    return int(value)


def check_compiled(compiled: Any) -> None:
    """ValueError unless ``compiled`` is None, False, or True with numba installed."""
    if compiled is not None and not isinstance(compiled, bool):
        raise ValueError(f"compiled={compiled!r} is not valid: must be None, True or False")
    if compiled and not compiled_step.available():
        raise ValueError('compiled=True needs numba: pip install "pkm-gym[fast]"')


def as_autoreset_mode(value: Any) -> AutoresetMode:
    """``value`` as an AutoresetMode (a mode or its name); ValueError naming the option
    and the modes otherwise."""
    try:
        return AutoresetMode(value)
    except ValueError:
        modes = [mode.value for mode in AutoresetMode]
        raise ValueError(
            f"autoreset_mode={value!r} is not valid: must be an AutoresetMode or one of {modes}"
        ) from None


def check_batched(options: EnvOptions) -> None:
    """ValueError naming the first option of ``UNBATCHED`` that ``options`` set."""
    for name, needed in UNBATCHED.items():
        if getattr(options, name) != needed:
            raise ValueError(
                f"{name}={getattr(options, name)!r} is not batched by the vector env; use "
                'gym.make_vec(..., vectorization_mode="sync") or "async"'
            )
