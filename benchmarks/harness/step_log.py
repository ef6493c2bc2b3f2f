"""Each step of an episode as a record's ``steps`` entry: the servo spec, the goal, every
measurement the controller saw and every action it gave, so that the episode can be fed
to a controller again (``replay``). The per-step arrays are stored exactly and compactly
(``pack``): features px and joint angles rad as float64, actions in [-1, 1] as float32,
visibility masks only where some point was hidden."""

from __future__ import annotations

import base64
import math
import zlib
from typing import Any

import numpy as np

from pkm_gym.measurement import Measurement, ServoSpec

#: The dtypes a packed array may have (little-endian, named as numpy names them).
PACKED_DTYPES = ("<f8", "<f4", "|b1")
#: The most bytes one packed array may declare, 64 MiB: 10,000 steps of 12 features
#: as float64 take under 1 MiB.
MAX_PACKED_BYTES = 64 * 2**20


def pack(array: np.ndarray, dtype: str) -> dict[str, Any]:
    """``array`` as JSON values: its shape, dtype and its bytes (zlib, base64)."""
    data = np.ascontiguousarray(array, dtype=np.dtype(dtype))
    return {
        "shape": list(data.shape),
        "dtype": dtype,
        "zlib_b64": base64.b64encode(zlib.compress(data.tobytes(), 6)).decode("ascii"),
    }


def unpack(packed: dict[str, Any]) -> np.ndarray:
    """The array ``pack`` wrote; ValueError for anything else. The data are inflated no
    further than the bytes the shape and dtype declare, themselves at most
    ``MAX_PACKED_BYTES``: a log that expands past them is refused before it does."""
    try:
        dtype, shape = packed["dtype"], packed["shape"]
        if dtype not in PACKED_DTYPES:
            raise ValueError(f"dtype {dtype!r} is not one of {PACKED_DTYPES}")
        if not isinstance(shape, list) or not all(_size(n) for n in shape):
            raise ValueError(f"shape {shape!r} is not a list of sizes (integers >= 0)")
        size = math.prod(shape) * np.dtype(dtype).itemsize
        if size > MAX_PACKED_BYTES:
            raise ValueError(f"shape {shape} declares {size} bytes, over {MAX_PACKED_BYTES}")
        inflater = zlib.decompressobj()
        raw = inflater.decompress(base64.b64decode(packed["zlib_b64"], validate=True), size + 1)
        if len(raw) > size:
            raise ValueError(f"its data expand past the {size} bytes of shape {shape} {dtype}")
        if len(raw) < size or not inflater.eof:
            raise ValueError(f"its data hold {len(raw)} of the {size} bytes of shape {shape}")
        return np.frombuffer(raw, dtype=np.dtype(dtype)).reshape(shape)
    except (KeyError, TypeError, ValueError, zlib.error) as error:
        raise ValueError(f"not a packed array: {error}") from error


def _size(value: Any) -> bool:
    """Whether ``value`` is an array size: an integer >= 0, not a bool."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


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
        spec = self.spec
        visible = np.array(self.visible, dtype=bool).reshape(-1, spec.n_points)
        features = np.array(self.features).reshape(-1, spec.n_features)
        return {
            "spec": spec.to_dict(),
            "goal_px": self.goal_px,
            "features_px": pack(features, "<f8"),
            "q": pack(np.array(self.q).reshape(-1, spec.n_joints), "<f8"),
            "visible": None if visible.all() else pack(visible, "|b1"),
            "actions": pack(np.array(self.actions).reshape(-1, spec.n_joints), "<f4"),
        }


def logged_measurements(steps: dict[str, Any]) -> tuple[ServoSpec, list[Measurement], np.ndarray]:
    """The spec, the measurements and the actions (T, n) float32 of a ``steps`` entry;
    ValueError naming what is missing or inconsistent."""
    try:
        spec = ServoSpec.from_dict(steps["spec"])
        goal, features, q = steps["goal_px"], unpack(steps["features_px"]), unpack(steps["q"])
        actions = unpack(steps["actions"]).astype(np.float32)
        hidden = steps.get("visible")
        visible = (
            np.ones((len(features), spec.n_points), bool) if hidden is None else unpack(hidden)
        )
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
