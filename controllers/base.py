"""The controller interface: built from a servo spec (or an env, which has one), then
``reset`` and ``act`` once per step on a ``Measurement``. Features are pixels (x right, y
down); joint angles rad."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np

from pkm_gym.envs.observation_codec import measurement_from
from pkm_gym.measurement import Measurement, ServoSpec

from .exploration import Exploration
from .joint_limits import step_within_limits
from .step_laws import gauss_newton_step


def fit_to_step(dq: np.ndarray, max_step: float) -> np.ndarray:
    """``dq`` (rad) scaled down, direction kept, so no joint moves more than
    ``max_step`` rad (the action bound); non-finite input gives no motion."""
    dq = np.asarray(dq, dtype=float)
    largest = float(np.abs(dq).max(initial=0.0))  # NaN or inf where dq holds one
    if not math.isfinite(largest):
        return np.zeros_like(dq)
    return dq if largest <= max_step else dq * (max_step / largest)


def servo_spec_of(spec_or_env: ServoSpec | gym.Env) -> ServoSpec:
    """``spec_or_env`` itself, or the ``servo_spec`` of a pkm-gym env (any wrapper)."""
    if isinstance(spec_or_env, ServoSpec):
        return spec_or_env
    spec = getattr(getattr(spec_or_env, "unwrapped", None), "servo_spec", None)
    if not isinstance(spec, ServoSpec):
        name = type(getattr(spec_or_env, "unwrapped", spec_or_env)).__name__
        raise ValueError(f"{name} is not a pkm-gym env (no servo_spec) nor a ServoSpec")
    return spec


class Controller(ABC):
    """A controller for one arm and camera, described by a ``ServoSpec``.

    It acts on measurements: pixel features, goal and visibility, and the joint angles of
    the encoders; the oracle baselines also read the measurement's ``privileged`` entries
    and say so in their names. ``reset`` and ``act`` take a ``Measurement``, or an env's
    ``(obs, info)``, which they decode (``envs.observation_codec``).
    """

    #: Name under which ``controllers.make`` builds it.
    name: str = ""
    #: True when the controller reads privileged (simulator-only) information.
    privileged: bool = False

    def __init__(self, spec_or_env: ServoSpec | gym.Env) -> None:
        self.spec = spec = servo_spec_of(spec_or_env)
        self.env = None if isinstance(spec_or_env, ServoSpec) else spec_or_env
        self.max_step = spec.max_step
        self.n_joints = spec.n_joints
        self._q_low, self._q_high = spec.q_low, spec.q_high
        self.events: list[tuple[int, str]] = []
        self.iteration = 0

    def measure(
        self, measurement_or_obs: Measurement | dict[str, np.ndarray], info: dict | None = None
    ) -> Measurement:
        """A measurement as it is, or the one in an env's ``obs`` and ``info``."""
        if isinstance(measurement_or_obs, Measurement):
            if info is not None:
                raise TypeError("give a Measurement alone, or an env's obs and info")
            measurement_or_obs.check(self.spec)
            return measurement_or_obs
        if info is None:
            raise TypeError("give a Measurement, or an env's obs and its info")
        return measurement_from(self.spec, measurement_or_obs, info)

    def to_action(self, dq: np.ndarray) -> np.ndarray:
        """Action in [-1, 1] (float32) for a joint displacement ``dq`` (rad), scaled down
        with its direction kept when it exceeds the bound."""
        return (fit_to_step(dq, self.max_step) / self.max_step).astype(np.float32)

    def limited_step(
        self,
        law,
        jacobian: np.ndarray,
        error: np.ndarray,
        q: np.ndarray,
        rows: np.ndarray | None = None,
    ):
        """``law(J, e)`` solved again without the joints blocked at a limit (rad), on
        the feature ``rows`` only (None: all)."""
        if rows is not None:
            jacobian, error = jacobian[rows], error[rows]
        return step_within_limits(law, jacobian, error, q, self._q_low, self._q_high)

    def exploring_move(
        self,
        exploration: Exploration,
        m: Measurement,
        damping: float,
        progress: bool,
    ) -> np.ndarray | None:
        """Record what the last exploratory move measured (the visible feature rows of
        ``m``), then the next move (rad), or None once exploration is done. With
        ``progress`` the move also carries the damped Gauss-Newton step on the joints
        measured so far (within the limits and the action bound, on the measured rows),
        so that exploring heads for the goal."""
        rows = m.visible_rows
        exploration.observe(m.features_px, m.q, rows)
        if exploration.done:
            return None
        joints = exploration.explored()
        if not progress or len(joints) == 0:
            return exploration.next_move()
        columns = np.zeros((m.features_px.size, self.n_joints))
        columns[:, joints] = exploration.partial_jacobian()
        law = partial(gauss_newton_step, damping=damping)
        step = fit_to_step(self.limited_step(law, columns, m.error_px, m.q, rows), self.max_step)
        return exploration.next_move(step)

    def log(self, event: str) -> None:
        """Record an event (e.g. ``"re-explore"``) at the current iteration."""
        self.events.append((self.iteration, event))

    # ----- the interface ----------------------------------------------------------------
    def reset(
        self, measurement_or_obs: Measurement | dict[str, np.ndarray], info: dict | None = None
    ) -> None:
        """Start a new episode from its first measurement (or the env's reset output)."""
        self.events = []
        self.iteration = 0
        self._reset(self.measure(measurement_or_obs, info))

    def act(
        self, measurement_or_obs: Measurement | dict[str, np.ndarray], info: dict | None = None
    ) -> np.ndarray:
        """The next action in [-1, 1]^n (float32; action 1 moves a joint ``max_step``
        rad) for the latest measurement (or the env's latest observation and info)."""
        action = self._act(self.measure(measurement_or_obs, info))
        self.iteration += 1
        return np.asarray(action, dtype=np.float32)

    @property
    def diagnostics(self) -> dict[str, Any]:
        """Phase, gain, the current Jacobian estimate (px/rad, or None) and events."""
        return {
            "phase": self.phase,
            "gain": self.gain,
            "jacobian": None if self.jacobian_estimate is None else self.jacobian_estimate.copy(),
            "events": list(self.events),
        }

    phase: str = "servo"
    gain: float = 1.0
    jacobian_estimate: np.ndarray | None = None

    @abstractmethod
    def _reset(self, m: Measurement) -> None: ...

    @abstractmethod
    def _act(self, m: Measurement) -> np.ndarray: ...
