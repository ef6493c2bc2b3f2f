"""Gymnasium environments of pkm-gym."""

from pkm_gym.envs.pkm_env import PKMEnv

__all__ = ["PKMEnv"]
