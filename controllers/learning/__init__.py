"""Training learned policies: SB3 and sbx reinforcement learning, DAgger and behaviour
cloning, the learned Jacobian, datasets, learning curves."""
