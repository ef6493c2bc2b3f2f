"""pkm-gym: uncalibrated, vision-based control of robot arms (Cucka and Ohya 1994)."""

from pkm_gym.rendering import default_gl_backend

default_gl_backend()

__version__ = "0.1.0"
