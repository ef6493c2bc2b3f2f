"""Learned perceptual kinematics: a network J(q) that gives the image Jacobian (px/rad)
at the joint angles q (rad), learned off line from logged motion, and the controller that
servoes with it through the same damped Gauss-Newton step as ``ibvs-exact``.

This is the comparison the report invites: PKM identifies the Jacobian on line with a
Kalman filter; this controller carries one identified off line, from finite differences
of the arm's own moves (``jacobian_training``), so it stays calibration-free but needs
data and holds only for the arm, camera and markers it was taught on.

A model is a folder of three files, read without running any code from them:
``jacobian.json`` (the layer widths, the joint normalisation, the output scale),
``jacobian.npz`` (the weights, float32, loaded with ``allow_pickle=False``) and
``training.json`` (the env id and options it was taught on, as for SB3 policies).
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from pkm_gym.files.atomic_files import write_bytes_atomic, write_text_atomic
from pkm_gym.files.nesting import loads_json
from pkm_gym.measurement import Measurement

from .ibvs import IBVSExactController
from .models.shipped_models import resolve_model
from .models.training_env import TRAINING_FILE, check_training_env

DESCRIPTION_FILE = "jacobian.json"
WEIGHTS_FILE = "jacobian.npz"
FORMAT = "pkm-gym jacobian-net 1"
#: Bounds on what a description may ask for, so a doctored file cannot make the loader
#: allocate without limit: layers, units per layer, joints, points.
MAX_LAYERS, MAX_WIDTH, MAX_JOINTS, MAX_POINTS = 8, 2048, 12, 64


@dataclass(frozen=True)
class JacobianNet:
    """An MLP from normalised joint angles to the image Jacobian, evaluated in numpy.

    ``weights[i]`` (in, out) and ``biases[i]`` (out,), tanh between layers, linear last
    layer; the input is ``inputs(q)`` (q rad, the controlled joints, scaled by
    ``q_low``/``q_high`` rad, and its sines and cosines); the output times
    ``scale_px_per_rad`` is J (2k, n)."""

    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    q_low: np.ndarray
    q_high: np.ndarray
    n_points: int
    scale_px_per_rad: float

    @property
    def n_joints(self) -> int:
        return len(self.q_low)

    @property
    def hidden(self) -> tuple[int, ...]:
        return tuple(w.shape[1] for w in self.weights[:-1])

    def inputs(self, q: np.ndarray) -> np.ndarray:
        """The network's input for ``q`` (..., n) rad: the angles mapped to [-1, 1] over
        the joint ranges, then their sines and cosines (..., 3n): the kinematic map is
        a polynomial in those."""
        q = np.asarray(q, dtype=float)
        scaled = (2.0 * q - (self.q_high + self.q_low)) / (self.q_high - self.q_low)
        return np.concatenate([scaled, np.sin(q), np.cos(q)], axis=-1)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """J (2k, n) px/rad at ``q`` (n,) rad, or (N, 2k, n) for a batch (N, n)."""
        q = np.asarray(q, dtype=float)
        h = self.inputs(q)
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = np.tanh(h @ w + b)
        out = (h @ self.weights[-1] + self.biases[-1]) * self.scale_px_per_rad
        return out.reshape(*q.shape[:-1], 2 * self.n_points, self.n_joints)

    def save(self, folder: Path) -> None:
        """Write ``jacobian.json`` and ``jacobian.npz`` into ``folder`` (atomically)."""
        folder.mkdir(parents=True, exist_ok=True)
        description = {
            "format": FORMAT,
            "hidden": list(self.hidden),
            "activation": "tanh",
            "n_joints": self.n_joints,
            "n_points": self.n_points,
            "q_low_rad": self.q_low.tolist(),
            "q_high_rad": self.q_high.tolist(),
            "scale_px_per_rad": self.scale_px_per_rad,
        }
        arrays = {f"w{i}": w.astype(np.float32) for i, w in enumerate(self.weights)}
        arrays |= {f"b{i}": b.astype(np.float32) for i, b in enumerate(self.biases)}
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        write_bytes_atomic(folder / WEIGHTS_FILE, buffer.getvalue())
        write_text_atomic(folder / DESCRIPTION_FILE, json.dumps(description, indent=2) + "\n")


def _layer_sizes(description: dict, where: Path) -> list[int]:
    """Input, hidden and output widths a description names; ValueError past the bounds."""
    hidden = description.get("hidden")
    n, k = description.get("n_joints"), description.get("n_points")
    counts = [n, k, *(hidden if isinstance(hidden, list) else [None])]
    if not all(isinstance(c, int) and not isinstance(c, bool) and c >= 1 for c in counts):
        raise ValueError(f"{where}: n_joints, n_points and hidden must be positive integers")
    if (
        len(hidden) > MAX_LAYERS
        or max(hidden, default=0) > MAX_WIDTH
        or n > MAX_JOINTS
        or k > MAX_POINTS
    ):
        raise ValueError(
            f"{where}: at most {MAX_LAYERS} hidden layers of {MAX_WIDTH}, {MAX_JOINTS} "
            f"joints and {MAX_POINTS} points"
        )
    return [3 * n, *hidden, 2 * k * n]


def load_jacobian_net(folder: Path) -> JacobianNet:
    """The network saved in ``folder``; ValueError naming what is missing or wrong (the
    format, a layer's shape or type, a non-finite weight or bound)."""
    try:
        text = (folder / DESCRIPTION_FILE).read_text()
        description = loads_json(text, str(folder / DESCRIPTION_FILE))
    except (OSError, ValueError) as error:
        raise ValueError(f"cannot read {folder / DESCRIPTION_FILE}: {error}") from error
    if not isinstance(description, dict) or description.get("format") != FORMAT:
        raise ValueError(f"{folder / DESCRIPTION_FILE} is not a {FORMAT!r} description")
    if description.get("activation") != "tanh":
        raise ValueError(f"{folder / DESCRIPTION_FILE}: activation must be 'tanh'")
    sizes = _layer_sizes(description, folder / DESCRIPTION_FILE)
    n = description["n_joints"]
    try:
        q_low = np.array(description["q_low_rad"], dtype=float)
        q_high = np.array(description["q_high_rad"], dtype=float)
        scale = float(description["scale_px_per_rad"])
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"{folder / DESCRIPTION_FILE}: bad joint bounds or scale") from error
    if q_low.shape != (n,) or q_high.shape != (n,) or not np.all(q_high > q_low):
        raise ValueError(f"{folder / DESCRIPTION_FILE}: need {n} joint bounds with high > low")
    if not (np.isfinite([*q_low, *q_high, scale]).all() and scale > 0):
        raise ValueError(f"{folder / DESCRIPTION_FILE}: bounds and scale must be finite, scale > 0")
    expected = {f"w{i}": (a, b) for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True))}
    expected |= {f"b{i}": (b,) for i, b in enumerate(sizes[1:])}
    arrays = _read_arrays(folder / WEIGHTS_FILE, expected)
    layers = range(len(sizes) - 1)
    return JacobianNet(
        tuple(arrays[f"w{i}"] for i in layers),
        tuple(arrays[f"b{i}"] for i in layers),
        q_low,
        q_high,
        description["n_points"],
        scale,
    )


def _read_arrays(path: Path, expected: dict[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """The float32 arrays of an uncompressed ``.npz``, each of the ``expected`` shape; its
    members' sizes are checked before any is read."""
    try:
        with zipfile.ZipFile(path) as archive:
            sizes = {info.filename.removesuffix(".npy"): info for info in archive.infolist()}
    except (OSError, zipfile.BadZipFile) as error:
        raise ValueError(f"cannot read the weights {path}: {error}") from error
    if set(sizes) != set(expected):
        raise ValueError(f"{path} holds {sorted(sizes)}; the description needs {sorted(expected)}")
    for name, shape in expected.items():
        limit = 4 * int(np.prod(shape)) + 1024  # float32 data and the .npy header
        if sizes[name].file_size > limit or sizes[name].compress_type != zipfile.ZIP_STORED:
            raise ValueError(f"{path}: {name} is not {shape} float32, uncompressed")
    try:
        with np.load(path, allow_pickle=False) as loaded:
            arrays = {name: loaded[name] for name in expected}
    except (OSError, ValueError) as error:  # a pickled (object) array among them
        raise ValueError(f"cannot read the weights {path}: {error}") from error
    for name, shape in expected.items():
        array = arrays[name]
        if array.dtype != np.float32 or array.shape != shape:
            raise ValueError(f"{path}: {name} is {array.dtype} {array.shape}, not float32 {shape}")
        if not np.isfinite(array).all():
            raise ValueError(f"{path}: {name} holds a non-finite weight")
    return {name: array.astype(float) for name, array in arrays.items()}


class LearnedJacobianController(IBVSExactController):
    """``ibvs-exact``'s damped Gauss-Newton step, with J from a ``JacobianNet`` at the
    measured joint angles instead of the simulator's: no privileged information. Built
    from the env it was taught on (its ``training.json`` must name that env's id and
    options but for the task's, as for SB3 policies); ``path`` names a shipped model
    (``shipped_jacobian_nets``) or a folder."""

    name = "jacobian-net"
    privileged = False
    phase = "servo"

    def __init__(self, env: gym.Env, path: str, gain: float = 1.0, damping: float = 10.0) -> None:
        if not isinstance(env, gym.Env):
            raise ValueError("a learned Jacobian is built from the env it was taught on")
        super().__init__(env, gain=gain, damping=damping)
        self.path = resolve_model(path, kind="jacobian")
        if not (self.path / DESCRIPTION_FILE).is_file():
            raise ValueError(f"no learned Jacobian at {self.path} (no {DESCRIPTION_FILE})")
        check_training_env(self.path / TRAINING_FILE, env)
        self.net = load_jacobian_net(self.path)
        spec = self.spec
        if self.net.n_joints != spec.n_joints or self.net.n_points != spec.n_points:
            raise ValueError(
                f"the learned Jacobian at {self.path} is for {self.net.n_joints} joints and "
                f"{self.net.n_points} points; the env has {spec.n_joints} and "
                f"{spec.n_points}"
            )

    def _reset(self, m: Measurement) -> None:
        self._hidden.start()
        self.jacobian_estimate = self.net(m.q)

    def _act(self, m: Measurement) -> np.ndarray:
        self.jacobian_estimate = self.net(m.q)
        return self._servo_step(m)
