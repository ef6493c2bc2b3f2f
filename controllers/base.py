"""The controller interface: built for an env from what it exposes, then ``reset`` and
``act`` once per env step. Features are pixels (x right, y down); joint angles rad."""

from __future__ import annotations

from abc import ABC, abstractmethod
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from pkm_gym.controllers.exploration import Exploration
from pkm_gym.controllers.joint_limits import step_within_limits
from pkm_gym.controllers.step_laws import gauss_newton_step
from pkm_gym.controllers.visibility import visible_rows


def feature_vector(info: dict[str, Any], key: str = "features_px") -> np.ndarray:
    """The (2k,) pixel feature vector [x1, y1, x2, y2, ...] from an env's ``info``."""
    return np.asarray(info[key], dtype=float).ravel()


def fit_to_step(dq: np.ndarray, max_step: float) -> np.ndarray:
    """``dq`` (rad) scaled down, direction kept, so no joint moves more than
    ``max_step`` rad (the action bound); non-finite input gives no motion."""
    dq = np.asarray(dq, dtype=float)
    if not np.all(np.isfinite(dq)):
        return np.zeros_like(dq)
    largest = float(np.max(np.abs(dq), initial=0.0))
    return dq if largest <= max_step else dq * (max_step / largest)


class Controller(ABC):
    """A controller for one pkm-gym env (any wrapper around ``PKMEnv``).

    It reads only the action scale and joint ranges the env exposes, the pixel features in
    ``info`` and the joint angles in the observation (encoders); the oracle baselines also
    read the ``privileged_*`` entries and say so in their names.
    """

    #: Name under which ``controllers.make`` builds it.
    name: str = ""
    #: True when the controller reads privileged (simulator-only) information.
    privileged: bool = False

    def __init__(self, env: gym.Env) -> None:
        base = env.unwrapped
        for attribute in ("max_step", "active", "q_low", "q_high", "action_to_radians"):
            if not hasattr(base, attribute):
                raise ValueError(f"{type(base).__name__} is not a pkm-gym env (no {attribute})")
        self.env = env
        self.max_step = float(base.max_step)
        self.n_joints = int(env.action_space.shape[0])
        active = np.asarray(base.active)
        self._q_low = np.asarray(base.q_low, dtype=float)[active]
        self._q_high = np.asarray(base.q_high, dtype=float)[active]
        self.events: list[tuple[int, str]] = []
        self.iteration = 0

    # ----- what the env gives ---------------------------------------------------------
    def joint_angles(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Controlled joint angles (rad) decoded from the observation's encoder part."""
        n_features = obs["achieved_goal"].shape[0]
        q_norm = np.asarray(obs["observation"][n_features : n_features + self.n_joints], float)
        return self._q_low + (q_norm + 1.0) * (self._q_high - self._q_low) / 2.0

    def visible_rows(self, obs: dict[str, np.ndarray]) -> np.ndarray | None:
        """Feature rows (2k,) measured in ``obs``, or None when all are (a hidden
        feature's row holds its last value; ``controllers.visibility``)."""
        return visible_rows(obs, self.n_joints)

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
        info: dict[str, Any],
        q: np.ndarray,
        damping: float,
        progress: bool,
        rows: np.ndarray | None = None,
    ) -> np.ndarray | None:
        """Record what the last exploratory move measured (the feature ``rows``; None:
        all), then the next move (rad), or None once exploration is done. With
        ``progress`` the move also carries the damped Gauss-Newton step on the joints
        measured so far (within the limits and the action bound, on the measured rows),
        so that exploring heads for the goal."""
        exploration.observe(feature_vector(info), q, rows)
        if exploration.done:
            return None
        joints = exploration.explored()
        if not progress or len(joints) == 0:
            return exploration.next_move()
        columns = np.zeros((len(feature_vector(info)), self.n_joints))
        columns[:, joints] = exploration.partial_jacobian()
        error = feature_vector(info, "goal_px") - feature_vector(info)
        law = partial(gauss_newton_step, damping=damping)
        step = fit_to_step(self.limited_step(law, columns, error, q, rows), self.max_step)
        return exploration.next_move(step)

    def log(self, event: str) -> None:
        """Record an event (e.g. ``"re-explore"``) at the current iteration."""
        self.events.append((self.iteration, event))

    # ----- the interface ----------------------------------------------------------------
    def reset(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        """Start a new episode from the env's reset output."""
        self.events = []
        self.iteration = 0
        self._reset(obs, info)

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        """The next action in [-1, 1]^n for the latest observation and info."""
        action = self._act(obs, info)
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
    def _reset(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None: ...

    @abstractmethod
    def _act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray: ...
