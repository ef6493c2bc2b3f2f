"""Gymnasium environments of pkm-gym."""

from pkm_gym.envs.pkm_env import PKMEnv
from pkm_gym.envs.vector.vector_env import PKMVectorEnv

__all__ = ["PKMEnv", "PKMVectorEnv"]
