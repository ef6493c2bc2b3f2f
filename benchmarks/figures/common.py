"""What every regenerated report figure shares: the check record, the sampling density,
the envs the figures are drawn from, and saving a matplotlib figure."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")

import pkm_gym  # noqa: E402, F401  (registers the envs, sets the headless GL default)

FIXED_CAMERA_ENV = "pkm_gym/Puma560EyeToHand-v0"
EYE_IN_HAND_ENV = "pkm_gym/Puma560EyeInHand-v0"
# The report's 2-DOF examples (section 2.2.3): J1, J2 move, J3..J6 held at Table 2.1.
TWO_DOF_FIXED_CAMERA = {"n_joints": 2, "n_markers": 1}
TWO_DOF_EYE_IN_HAND = {"n_joints": 2, "n_markers": 1, "landmarks": "far"}
SETUP_SEED = 0  # reset seed that fixes an env's camera before its maps are sampled


@dataclass(frozen=True)
class FigureCheck:
    """One claim of the report set beside what our models measure.

    ``file`` is the PNG (in the output folder) that shows it, or None for a table;
    ``values`` are the numbers behind ``measured`` (units in their names); ``details``
    is extra markdown (a table) printed under the check."""

    figure: str
    file: str | None
    claim: str
    measured: str
    holds: bool
    values: Mapping[str, float] = field(default_factory=dict)
    details: str = ""


@dataclass(frozen=True)
class Sampling:
    """How densely the figures sample joint space and how many seeded tasks they run."""

    wrist_samples: int  # J5 values per curve of Figure 2.3
    fixed_j1_samples: int  # J1 cross-sections of Figures 2.5 and 2.6
    fixed_j2_samples: int  # J2 samples over one full turn, Figures 2.5 and 2.6
    eye_in_hand_samples: int  # J1 and J2 samples over the quarter revolution, 2.7/2.8
    cost_samples: int  # J1 and J2 samples of the cost surface, Figure 3.2
    positioning_seeds: int  # seeded 2-DOF tasks scored for Figure 3.2
    tangent_seeds: int  # seeded 6-DOF tasks whose tangents are scored, Figure 3.4

    @classmethod
    def for_mode(cls, quick: bool) -> Sampling:
        """The reduced sampling of the tests (``quick``) or the full one of the docs."""
        if quick:
            return cls(41, 17, 37, 13, 25, 5, 1)
        return cls(201, 65, 145, 61, 81, 20, 10)


def make_env(env_id: str, **kwargs) -> gym.Env:
    """``gym.make(env_id, **kwargs)`` reset once with ``SETUP_SEED`` so that its camera
    model is set (the fixed camera's pose is read at reset)."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=SETUP_SEED)
    return env
