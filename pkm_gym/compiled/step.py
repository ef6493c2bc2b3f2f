"""The native vector env's step in compiled loops (numba, optional).

The numpy step (``Sensor.view_q``, then the vector env's visibility, observation and
reward in whole-array operations) makes a few dozen passes over small arrays per step,
most of its time the batched DH chain's stacked 4x4 products. ``StepKernels`` runs the
same arithmetic one arm at a time in compiled loops, each a single pass:

- ``project``: the DH chain, the camera (fixed, or the wrist camera's pose in the hand)
  and the pinhole projection, as ``Sensor.project_q``: pixels (N, k, 2) px and depths
  (N, k) m;
- ``frames``: every DH frame's world pose, as ``Sensor.chain_frames`` (the privileged
  Jacobian and pose error);
- ``measure``: pixel noise (drawn beforehand by numpy, so that the generators are
  consumed as in the numpy path), the behind-the-camera rule, visibility and the
  failure code (0 none, 1 behind the camera, 2 left the image), as the vector env's
  numpy ``_measure``;
- ``observe``: normalised features, the observation vector, the RMS point error (px),
  success and the reward (dense, sparse or log), as the vector env's ``_observe`` and
  ``FeatureReward``;

and ``command`` moves the joints as ``pkm_gym.measurement.commanded_angles`` commands
them (bit for bit). Everything is float64 as in numpy (observations float32 as there);
the results equal the numpy path's to rounding, about 3e-13 px
(``tests/test_compiled_step.py``).
Compilation is lazy and cached on disk (``cache=True``): nothing compiles at import,
the first step of a new process loads the cached machine code. Without numba installed
(``pip install pkm-gym[fast]``) ``available()`` is False and the vector env takes the
numpy path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pkm_gym.sensor import Sensor

try:
    import numba
except ImportError:  # the fast extra is not installed
    numba = None

#: Reward kinds by code, as ``FeatureReward.kind`` names them.
REWARD_CODES = {"dense": 0, "sparse": 1, "log": 2}
_LOG_101 = math.log(101.0)  # as reward.LOG_101: the log reward is -1 at 100 px
_FLOAT_MAX = float(np.finfo(np.float64).max)  # numpy's nan_to_num of +inf


def _project(
    q, dh, base, cam_in_hand, fixed, points, in_hand, optics, pixels, depths
):  # pragma: no cover
    """Pixels (N, k, 2) px and depths (N, k) m of the tracked points for joint angles
    ``q`` (N, n) rad. ``dh`` rows (a, cos alpha, sin alpha, d) m; ``base`` the pose
    (4, 4) of DH frame 0 in the world; ``fixed`` the fixed camera [R | t] (3, 4) world
    to optical, or (0, 4) for the wrist camera at ``cam_in_hand`` (4, 4, optical frame
    in frame n); ``points`` (k, 3) m in frame n (``in_hand``) or in the world;
    ``optics`` (focal px, cx px, cy px)."""
    chain, link, hand = np.empty((3, 4)), np.empty((3, 4)), np.empty((3, 4))
    rot, centre, world = np.empty((3, 3)), np.empty(3), np.empty(3)
    focal, cx, cy = optics[0], optics[1], optics[2]
    wrist = fixed.shape[0] == 0
    for m in range(q.shape[0]):
        # A_{0,n} = A_1 A_2 ... A_n (rows 0-2; row 3 is 0 0 0 1), then base A_{0,n}.
        for i in range(dh.shape[0]):
            a, ca, sa, d = dh[i, 0], dh[i, 1], dh[i, 2], dh[i, 3]
            cb, sb = math.cos(q[m, i]), math.sin(q[m, i])
            link[0, 0], link[0, 1], link[0, 2], link[0, 3] = cb, -ca * sb, sa * sb, a * cb
            link[1, 0], link[1, 1], link[1, 2], link[1, 3] = sb, ca * cb, -sa * cb, a * sb
            link[2, 0], link[2, 1], link[2, 2], link[2, 3] = 0.0, sa, ca, d
            if i == 0:
                chain[:] = link
                continue
            for r in range(3):
                c0, c1, c2, c3 = chain[r, 0], chain[r, 1], chain[r, 2], chain[r, 3]
                for c in range(4):
                    chain[r, c] = c0 * link[0, c] + c1 * link[1, c] + c2 * link[2, c]
                chain[r, 3] += c3
        for r in range(3):
            for c in range(4):
                hand[r, c] = (
                    base[r, 0] * chain[0, c] + base[r, 1] * chain[1, c] + base[r, 2] * chain[2, c]
                )
            hand[r, 3] += base[r, 3]
        if wrist:  # the camera's pose: hand @ cam_in_hand
            for r in range(3):
                for c in range(3):
                    rot[r, c] = (
                        hand[r, 0] * cam_in_hand[0, c]
                        + hand[r, 1] * cam_in_hand[1, c]
                        + hand[r, 2] * cam_in_hand[2, c]
                    )
                centre[r] = (
                    hand[r, 0] * cam_in_hand[0, 3]
                    + hand[r, 1] * cam_in_hand[1, 3]
                    + hand[r, 2] * cam_in_hand[2, 3]
                    + hand[r, 3]
                )
        for p in range(points.shape[0]):
            for r in range(3):
                if in_hand:
                    world[r] = (
                        hand[r, 0] * points[p, 0]
                        + hand[r, 1] * points[p, 1]
                        + hand[r, 2] * points[p, 2]
                        + hand[r, 3]
                    )
                else:
                    world[r] = points[p, r]
            if wrist:
                x = y = z = 0.0
                for j in range(3):
                    offset = world[j] - centre[j]
                    x += offset * rot[j, 0]
                    y += offset * rot[j, 1]
                    z += offset * rot[j, 2]
            else:
                x = fixed[0, 0] * world[0] + fixed[0, 1] * world[1] + fixed[0, 2] * world[2]
                y = fixed[1, 0] * world[0] + fixed[1, 1] * world[1] + fixed[1, 2] * world[2]
                z = fixed[2, 0] * world[0] + fixed[2, 1] * world[1] + fixed[2, 2] * world[2]
                x, y, z = x + fixed[0, 3], y + fixed[1, 3], z + fixed[2, 3]
            depths[m, p] = z
            pixels[m, p, 0] = focal * x / z + cx
            pixels[m, p, 1] = focal * y / z + cy


def _frames(q, dh, base, frames):  # pragma: no cover
    """World poses ``frames`` (N, n+1, 4, 4) of DH frames 0..n for joint angles ``q``
    (N, n) rad, as ``Sensor.chain_frames``: frame 0 at ``base``, frame i+1 frame i
    times the link matrix A_{i,i+1}."""
    for m in range(q.shape[0]):
        frames[m, 0] = base
        for i in range(dh.shape[0]):
            a, ca, sa, d = dh[i, 0], dh[i, 1], dh[i, 2], dh[i, 3]
            cb, sb = math.cos(q[m, i]), math.sin(q[m, i])
            before, after = frames[m, i], frames[m, i + 1]
            for r in range(4):
                h0, h1, h2, h3 = before[r, 0], before[r, 1], before[r, 2], before[r, 3]
                after[r, 0] = h0 * cb + h1 * sb
                after[r, 1] = -h0 * ca * sb + h1 * ca * cb + h2 * sa
                after[r, 2] = h0 * sa * sb - h1 * sa * cb + h2 * ca
                after[r, 3] = h0 * a * cb + h1 * a * sb + h2 * d + h3


def _measure(pixels, depths, noise, corner, visible, codes):  # pragma: no cover
    """In place on ``pixels`` (M, k, 2) px: an arm with a point behind the camera
    (depth <= 0) keeps its noiseless pixels, non-finite ones replaced as numpy's
    ``nan_to_num`` replaces them, its points visible where in front; any other arm
    adds ``noise`` (M, k, 2) px (or none when ``noise`` has no rows), a point visible
    when inside [0, corner]. ``codes`` (M,): 1 behind, 2 a point left the image, else 0."""
    noisy = noise.shape[0] > 0
    for m in range(pixels.shape[0]):
        behind = False
        for p in range(pixels.shape[1]):
            if depths[m, p] <= 0.0:
                behind = True
        every = True
        for p in range(pixels.shape[1]):
            if behind:
                for c in range(2):
                    value = pixels[m, p, c]
                    if math.isnan(value):
                        pixels[m, p, c] = 0.0
                    elif math.isinf(value):
                        pixels[m, p, c] = _FLOAT_MAX if value > 0 else -_FLOAT_MAX
                seen = depths[m, p] > 0.0
            else:
                seen = True
                for c in range(2):
                    if noisy:
                        pixels[m, p, c] += noise[m, p, c]
                    value = pixels[m, p, c]
                    if not (value >= 0.0 and value <= corner[c]):
                        seen = False
            visible[m, p] = seen
            every = every and seen
        codes[m] = 1 if behind else (0 if every else 2)


def _observe(
    features,
    visible,
    codes,
    desired,
    q,
    gain,
    offset,
    scale,
    inverse_scale,
    reward,
    achieved,
    observation,
    rms,
    success,
    rewards,
):  # pragma: no cover
    """Per arm: ``achieved`` (N, 2k) float32, the features (N, 2k) px normalised to
    [-1, 1] (clipped); ``observation`` (N, 2k + n + k) float32: achieved, the joints
    normalised (``q * gain - offset``, q (N, >= n) rad), visibility as 0/1; ``rms``
    (N,) the RMS point error (px) against ``desired`` (N, 2k) float32; ``success`` (N,)
    no failure and rms <= the success bound; ``rewards`` (N,) float32. ``scale`` px per
    normalised unit (2k,); ``reward`` (kind code, px per half-diagonal, success px)."""
    n_features, n_joints = features.shape[1], gain.shape[0]
    n_points = n_features // 2
    kind, per_px, success_px = reward[0], reward[1], reward[2]
    for m in range(features.shape[0]):
        total = 0.0
        for j in range(n_features):
            value = features[m, j] * inverse_scale[j] - 1.0
            if value < -1.0:
                value = -1.0
            if value > 1.0:
                value = 1.0
            single = np.float32(value)
            achieved[m, j], observation[m, j] = single, single
            diff = np.float64(single - desired[m, j]) * scale[j]
            total += diff * diff
        for j in range(n_joints):
            observation[m, n_features + j] = np.float32(q[m, j] * gain[j] - offset[j])
        for p in range(n_points):
            observation[m, n_features + n_joints + p] = 1.0 if visible[m, p] else 0.0
        error = math.sqrt(total / n_points)
        rms[m] = error
        success[m] = codes[m] == 0 and error <= success_px
        if kind == 1:
            rewards[m] = -np.float32(1.0 if error > success_px else 0.0)
        elif kind == 2:
            rewards[m] = -np.float32(math.log1p(error) / _LOG_101)
        else:
            rewards[m] = -np.float32(error * per_px)


def _command(q, actions, max_step, low, high, moving, steps, limited):  # pragma: no cover
    """In place, for the ``moving`` arms (N,): joints ``q[:, :n]`` (rad) moved by
    ``actions`` (N, n) clipped to [-1, 1] times ``max_step`` (rad), then clipped to
    [low, high] (n,) rad, and ``steps`` counted; ``limited`` (N,): a limit cut a joint
    of a moving arm (``pkm_gym.measurement.commanded_angles``)."""
    for m in range(q.shape[0]):
        cut = False
        if moving[m]:
            for j in range(actions.shape[1]):
                action = min(max(actions[m, j], -1.0), 1.0)
                target = q[m, j] + action * max_step
                value = min(max(target, low[j]), high[j])
                cut = cut or value != target
                q[m, j] = value
            steps[m] += 1
        limited[m] = cut


def _compile(function):
    """``function`` compiled on its first call, its machine code cached on disk."""
    return numba.njit(cache=True, nogil=True, error_model="numpy")(function)


if numba is not None:
    _project_compiled, _frames_compiled, _measure_compiled, _observe_compiled = (
        _compile(function) for function in (_project, _frames, _measure, _observe)
    )
    _command_compiled = _compile(_command)


class RewardTerms(Protocol):
    """What the kernels read of a reward (``pkm_gym.envs.reward.FeatureReward``)."""

    kind: str  # a key of REWARD_CODES
    scale: np.ndarray  # (2k,) px per normalised unit
    inverse_scale: np.ndarray  # (2k,) 1 / scale
    success_px: float  # RMS point error of success, px
    per_px: float  # dense reward per px of RMS error


def available() -> bool:
    """True when numba is installed (the compiled step can run)."""
    return numba is not None


@dataclass(frozen=True)
class StepKernels:
    """The compiled step's constant inputs for one sensor and reward (the module doc);
    ``for_sensor`` builds them. Arrays float64, contiguous."""

    dh: np.ndarray  # (n, 4): a m, cos alpha, sin alpha, d m
    base: np.ndarray  # (4, 4) DH frame 0 in the world
    cam_in_hand: np.ndarray  # (4, 4) optical frame in frame n
    fixed: np.ndarray  # (3, 4) fixed camera [R | t], or (0, 4) for the wrist camera
    points: np.ndarray  # (k, 3) m, in frame n or in the world
    in_hand: bool
    optics: np.ndarray  # (3,) focal, cx, cy, px
    corner: np.ndarray  # (2,) image width, height, px
    scale: np.ndarray  # (2k,) px per normalised unit
    inverse_scale: np.ndarray  # (2k,)
    reward: np.ndarray  # (3,) kind code, px per half-diagonal, success px

    @classmethod
    def for_sensor(cls, sensor: Sensor, reward: RewardTerms) -> StepKernels:
        """The kernels' inputs for ``sensor`` (its fixed camera fixed) and ``reward``
        (``pkm_gym.envs.reward.FeatureReward``). RuntimeError without numba, ValueError
        for a reward kind not in ``REWARD_CODES``."""
        if numba is None:
            raise RuntimeError('the compiled step needs numba: pip install "pkm-gym[fast]"')
        if reward.kind not in REWARD_CODES:
            raise ValueError(f"reward {reward.kind!r} is not one of {sorted(REWARD_CODES)}")
        chain = sensor.chain_arrays()
        return cls(
            dh=chain.dh,
            base=chain.base,
            cam_in_hand=chain.cam_in_hand,
            fixed=chain.fixed,
            points=chain.points,
            in_hand=chain.in_hand,
            optics=np.array([sensor.focal, *sensor.principal_point], dtype=float),
            corner=np.ascontiguousarray(sensor.image_corner, dtype=float),
            scale=np.ascontiguousarray(reward.scale, dtype=float),
            inverse_scale=np.ascontiguousarray(reward.inverse_scale, dtype=float),
            reward=np.array(
                [REWARD_CODES[reward.kind], reward.per_px, reward.success_px], dtype=float
            ),
        )

    def project(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, k, 2) px and depths (N, k) m for joint angles ``q`` (N, n) rad,
        as ``Sensor.project_q`` (non-finite pixels where a depth is 0)."""
        q = np.ascontiguousarray(q, dtype=float)
        k = len(self.points)
        pixels, depths = np.empty((len(q), k, 2)), np.empty((len(q), k))
        _project_compiled(
            q,
            self.dh,
            self.base,
            self.cam_in_hand,
            self.fixed,
            self.points,
            self.in_hand,
            self.optics,
            pixels,
            depths,
        )
        return pixels, depths

    def frames(self, q: np.ndarray) -> np.ndarray:
        """World poses (N, n+1, 4, 4) of DH frames 0..n for joint angles ``q`` (N, n)
        rad, as ``Sensor.chain_frames`` (the privileged Jacobian and pose error)."""
        q = np.ascontiguousarray(q, dtype=float)
        frames = np.empty((len(q), len(self.dh) + 1, 4, 4))
        _frames_compiled(q, self.dh, self.base, frames)
        return frames

    def measure(
        self, pixels: np.ndarray, depths: np.ndarray, noise: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Visibility (M, k) and failure codes (M,) int8 of ``project``'s output, whose
        ``pixels`` (M, k, 2) take the noise (px; None: none) and the behind-the-camera
        rule in place (the module doc)."""
        if noise is None:
            noise = np.empty((0, *pixels.shape[1:]))
        visible = np.empty(depths.shape, dtype=bool)
        codes = np.empty(len(depths), dtype=np.int8)
        _measure_compiled(pixels, depths, noise, self.corner, visible, codes)
        return visible, codes

    def observe(
        self,
        features: np.ndarray,
        visible: np.ndarray,
        codes: np.ndarray,
        desired: np.ndarray,
        q: np.ndarray,
        gain: np.ndarray,
        offset: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Achieved goals (N, 2k) and observation vectors (N, 2k + n + k), float32; RMS
        point errors (N,) px; success (N,); rewards (N,) float32, for features (N, 2k)
        px, visibility (N, k), failure codes (N,), desired goals (N, 2k) float32 and
        joints ``q`` (N, >= n) rad normalised by ``gain`` and ``offset`` (n,)."""
        arms, n_features = features.shape
        n_joints, n_points = len(gain), n_features // 2
        achieved = np.empty((arms, n_features), dtype=np.float32)
        observation = np.empty((arms, n_features + n_joints + n_points), dtype=np.float32)
        rms, success = np.empty(arms), np.empty(arms, dtype=bool)
        rewards = np.empty(arms, dtype=np.float32)
        _observe_compiled(
            features,
            visible,
            codes,
            desired,
            q,
            gain,
            offset,
            self.scale,
            self.inverse_scale,
            self.reward,
            achieved,
            observation,
            rms,
            success,
            rewards,
        )
        return achieved, observation, rms, success, rewards


def command(
    q: np.ndarray,
    actions: np.ndarray,
    max_step: float,
    low: np.ndarray,
    high: np.ndarray,
    moving: np.ndarray,
    steps: np.ndarray,
) -> np.ndarray:
    """Move the ``moving`` arms (N,) of ``q`` (N, >= n) rad in place by ``actions``
    (N, n), as ``pkm_gym.measurement.commanded_angles`` commands them (``max_step``
    rad, limits ``low``, ``high`` (n,) rad), and count their ``steps`` (N,) int64; the
    mask (N,) of the moving arms a joint limit cut."""
    limited = np.empty(len(q), dtype=bool)
    _command_compiled(q, actions, float(max_step), low, high, moving, steps, limited)
    return limited
