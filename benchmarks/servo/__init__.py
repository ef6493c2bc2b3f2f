"""A controller run on an arm through the hardware boundary (``pkm_gym.hardware``): the
servo loop, and the ``pkm-gym servo`` session that logs each episode as the harness does."""
