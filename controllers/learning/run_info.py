"""What the training records of the SB3, sbx and imitation trainers say about the
software a run used (``versions``) and the machine it ran on (``machine``)."""

from __future__ import annotations

import os
import platform
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import stable_baselines3
import torch

import pkm_gym


def versions() -> dict[str, str]:
    """The versions of Python and of the packages a run used."""
    return {
        "python": platform.python_version(),
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gym.__version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "pkm_gym": pkm_gym.__version__,
    }


def machine() -> dict[str, Any]:
    """The platform, its processor and cores, and the threads torch uses now."""
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
    }
