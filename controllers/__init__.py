"""Controllers that act on pkm-gym environments: the report's PKM controller, classic
visual-servoing baselines and learned-policy adapters share one interface here."""

from .base import Controller
from .registry import CONTROLLERS, make, parameters, register_controller

__all__ = ["CONTROLLERS", "Controller", "make", "parameters", "register_controller"]
