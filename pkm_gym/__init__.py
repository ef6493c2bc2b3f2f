"""pkm-gym: uncalibrated, vision-based control of robot arms (Cucka and Ohya 1994)."""

from pkm_gym.rendering import default_gl_backend

default_gl_backend()

from pkm_gym.registry import register_robot  # noqa: E402  (after the GL default)

__version__ = "0.1.0"
__all__ = ["register_robot"]


def _register() -> None:
    """Register every robot x view task and the report's examples with Gymnasium
    (``pkm_gym.registry``)."""
    from pkm_gym.registry import register_envs, register_report_examples
    from pkm_gym.robots import ROBOTS

    for robot in ROBOTS.values():
        register_envs(robot)
    register_report_examples()


_register()
