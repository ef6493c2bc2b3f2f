"""The native vector env (``PKMVectorEnv``: every arm stepped together, equal to the
single env to 1e-9) by concern, and its stable-baselines3 ``VecEnv`` adapter."""
