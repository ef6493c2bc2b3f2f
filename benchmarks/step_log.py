"""Each step of an episode as a record's ``steps`` entry: the servo spec, the goal, every
measurement the controller saw and every action it gave, so that the episode can be fed
to a controller again (``replay``). JSON lists of exact floats (Python's shortest
round-trip form): px for features, rad for joint angles, actions in [-1, 1]; the
visibility masks only where some point was hidden."""

from __future__ import annotations

from typing import Any

import numpy as np

from pkm_gym.measurement import Measurement, ServoSpec


class StepLog:
    """Collects the measurements (T + 1) and actions (T) of one episode."""

    def __init__(self, spec: ServoSpec) -> None:
        self.spec = spec
        self.goal_px: list[float] | None = None
        self.features: list[list[float]] = []
        self.q: list[list[float]] = []
        self.visible: list[list[bool]] = []
        self.actions: list[list[float]] = []

    def measured(self, m: Measurement) -> None:
        """Log the measurement a controller is about to see (or the final one)."""
        if self.goal_px is None:
            self.goal_px = m.goal_px.tolist()
        self.features.append(m.features_px.tolist())
        self.q.append(m.q.tolist())
        self.visible.append(m.visible.tolist())

    def acted(self, action: np.ndarray) -> None:
        """Log the action given for the last measurement."""
        self.actions.append(np.asarray(action, dtype=np.float32).tolist())

    def to_record(self) -> dict[str, Any]:
        """The ``steps`` entry of an episode record."""
        hidden = any(not all(mask) for mask in self.visible)
        return {
            "spec": self.spec.to_dict(),
            "goal_px": self.goal_px,
            "features_px": self.features,
            "q": self.q,
            "visible": self.visible if hidden else None,
            "actions": self.actions,
        }


def logged_measurements(steps: dict[str, Any]) -> tuple[ServoSpec, list[Measurement], np.ndarray]:
    """The spec, the measurements and the actions (T, n) float32 of a ``steps`` entry;
    ValueError naming what is missing or inconsistent."""
    try:
        spec = ServoSpec.from_dict(steps["spec"])
        goal, features, q = steps["goal_px"], steps["features_px"], steps["q"]
        actions = np.asarray(steps["actions"], dtype=np.float32).reshape(-1, spec.n_joints)
        visible = steps.get("visible") or [[True] * spec.n_points] * len(features)
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"not a step log: {error}") from error
    if not len(features) == len(q) == len(visible) == len(actions) + 1:
        raise ValueError(
            f"a step log needs one measurement more than actions: {len(features)} features, "
            f"{len(q)} joint readings, {len(visible)} masks, {len(actions)} actions"
        )
    measurements = [
        Measurement(f, goal, np.asarray(mask, dtype=bool), angles)
        for f, angles, mask in zip(features, q, visible, strict=True)
    ]
    for m in measurements:
        m.check(spec)
    return spec, measurements, actions
