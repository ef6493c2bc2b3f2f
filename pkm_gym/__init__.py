"""pkm-gym: uncalibrated, vision-based control of robot arms (Cucka and Ohya 1994)."""

from pkm_gym.rendering import default_gl_backend

default_gl_backend()

__version__ = "0.1.0"


def _register() -> None:
    """Register the four tasks with Gymnasium (ids ``pkm_gym/<Robot><Camera>-v0``)."""
    import gymnasium as gym

    for robot, title in (("puma560", "Puma560"), ("js10", "Js10")):
        for camera, suffix in (("eye_to_hand", "EyeToHand"), ("eye_in_hand", "EyeInHand")):
            env_id = f"pkm_gym/{title}{suffix}-v0"
            if env_id not in gym.registry:
                gym.register(
                    id=env_id,
                    entry_point="pkm_gym.envs:PKMEnv",
                    kwargs={"robot": robot, "camera": camera},
                    max_episode_steps=200,
                )


_register()
