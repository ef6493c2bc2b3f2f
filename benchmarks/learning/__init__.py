"""Runs for the learned baselines: expert episodes as a Minari dataset, and the RL sweep
and budget queue."""
