"""pkm-gym: uncalibrated, vision-based control of robot arms (Cucka and Ohya 1994)."""

from pkm_gym.rendering import default_gl_backend

default_gl_backend()

__version__ = "0.1.0"


def _register() -> None:
    """Register every robot x view task with Gymnasium (``pkm_gym.registry.env_id``)."""
    import gymnasium as gym

    from pkm_gym.registry import MAX_EPISODE_STEPS, robot_view_ids

    for env_id, (robot, camera) in robot_view_ids().items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="pkm_gym.envs:PKMEnv",
                kwargs={"robot": robot, "camera": camera},
                max_episode_steps=MAX_EPISODE_STEPS,
            )


_register()
