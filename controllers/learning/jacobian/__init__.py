"""The learned Jacobian J(q): data from random moves, the network and its fit, the
training run (checkpointed) and its files."""
