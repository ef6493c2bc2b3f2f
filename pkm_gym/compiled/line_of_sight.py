"""The batched line of sight (``pkm_gym.tasks.line_of_sight.SightLines.check``) in one
compiled loop (numba, optional).

``SightLines.check`` builds arrays over every (configuration, point, geom) triple and
runs MuJoCo's ray tests on the pairs its bounding-sphere test keeps: a few dozen numpy
passes over large temporaries per refill of the task bank. ``check`` here makes the same
tests one ray and one geom at a time: the geom's world pose from the DH frames, the
bounding sphere, then the plane, capsule, cylinder or box test, each term, margin and
three-valued verdict (blocked, unsure, clear) written as ``SightLines`` writes it. Both
compute the same float64 expressions, in other orders (about 1e-16 m apart), far inside
the ``grazing`` margin within which a verdict is unsure, so they agree on every ray but
one that falls within a rounding of a margin's edge (``tests/test_line_of_sight.py``
compares them on sampled configurations of every robot and camera).

Without numba installed (``pip install pkm-gym[fast]``) ``available()`` is False and
``SightLines`` runs its numpy test.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

try:
    import numba
except ImportError:  # the fast extra is not installed
    numba = None

#: As ``pkm_gym.tasks.line_of_sight``: MuJoCo's mjMINVAL, and the margin (rad) of a ray
#: too near parallel with a face or an axis. Its ``GRAZING`` margin (m, m^2) is an
#: argument of ``check``.
MINVAL, SLANT = 1e-15, 1e-12
_GEOM = mujoco.mjtGeom
PLANE, CAPSULE, CYLINDER, BOX = (
    int(kind)
    for kind in (_GEOM.mjGEOM_PLANE, _GEOM.mjGEOM_CAPSULE, _GEOM.mjGEOM_CYLINDER, _GEOM.mjGEOM_BOX)
)


def _jit(function):
    """``function`` compiled (machine code cached on disk) where numba is installed."""
    if numba is None:
        return function
    return numba.njit(cache=True, nogil=True)(function)


# A three-valued truth is a pair (yes, no): both False is unsure.
@_jit
def _at_least(a, b, margin):  # pragma: no cover
    gap = a - b
    return gap >= margin, gap < -margin


@_jit
def _and(first, second):  # pragma: no cover
    return first[0] and second[0], first[1] or second[1]


@_jit
def _quad(a, b, c, grazing):  # pragma: no cover
    """Real roots of a x^2 + 2 b x + c = 0 (three-valued) and the roots x0 <= x1."""
    det = b * b - a * c
    real = _and(_at_least(det, 0.0, grazing), _at_least(a, MINVAL, SLANT))
    root = math.sqrt(max(det, 0.0))
    safe = a if a > 0 else 1.0
    return real, (-b - root) / safe, (-b + root) / safe


@_jit
def _face(numerator, direction, grazing):  # pragma: no cover
    """x = numerator / direction; whether the ray lies in the face's plane, or parallel
    to it and away."""
    slanted = abs(direction) < SLANT
    x = numerator / (1.0 if slanted else direction)
    in_plane = slanted and abs(numerator) < grazing
    return x, in_plane, slanted and not in_plane


@_jit
def _hit(conditions, x, limit, grazing):  # pragma: no cover
    return _and(_and(conditions, _at_least(x, 0.0, grazing)), _at_least(limit, x, grazing))


@_jit
def _faces_or_skip(hit, in_plane, away):  # pragma: no cover
    return hit[0] and not in_plane and not away, (hit[1] and not in_plane) or away


@_jit
def _tally(state, bounded, hit):  # pragma: no cover
    """(blocked, unsure) so far, with one more candidate hit (and the bounding test)."""
    yes, no = _and(bounded, hit)
    return state[0] or yes, state[1] or (not yes and not no)


@_jit
def _plane(lp, lv, size, limit, bounded, state, grazing):  # pragma: no cover
    x, in_plane, away = _face(-lp[2], lv[2], grazing)
    conditions = _at_least(-lv[2], MINVAL, SLANT)
    for axis in range(2):
        inside = _at_least(size[axis], abs(lp[axis] + x * lv[axis]), grazing)
        sized = size[axis] > 0
        conditions = _and(conditions, (inside[0] or not sized, inside[1] and sized))
    return _tally(
        state, bounded, _faces_or_skip(_hit(conditions, x, limit, grazing), in_plane, away)
    )


@_jit
def _round_side(lp, lv, radius, half, limit, bounded, state, grazing):  # pragma: no cover
    a = lv[0] ** 2 + lv[1] ** 2
    b = lv[0] * lp[0] + lv[1] * lp[1]
    c = lp[0] ** 2 + lp[1] ** 2 - radius**2
    real, x0, x1 = _quad(a, b, c, grazing)
    first = _at_least(x0, 0.0, grazing)
    between = _at_least(half, abs(lp[2] + x0 * lv[2]), grazing)
    state = _tally(state, bounded, _hit(_and(_and(real, first), between), x0, limit, grazing))
    between = _at_least(half, abs(lp[2] + x1 * lv[2]), grazing)
    not_first = (first[1], first[0])
    return _tally(state, bounded, _hit(_and(_and(real, not_first), between), x1, limit, grazing))


@_jit
def _capsule(lp, lv, size, limit, bounded, state, grazing):  # pragma: no cover
    radius, half = size[0], size[1]
    state = _round_side(lp, lv, radius, half, limit, bounded, state, grazing)
    a = lv[0] * lv[0] + lv[1] * lv[1] + lv[2] * lv[2]
    for side in (1.0, -1.0):
        c0, c1, c2 = lp[0], lp[1], lp[2] - side * half
        b = lv[0] * c0 + lv[1] * c1 + lv[2] * c2
        c = c0 * c0 + c1 * c1 + c2 * c2 - radius**2
        real, x0, x1 = _quad(a, b, c, grazing)
        for x in (x0, x1):
            half_sphere = _at_least(side * (lp[2] + x * lv[2]), half, grazing)
            state = _tally(state, bounded, _hit(_and(real, half_sphere), x, limit, grazing))
    return state


@_jit
def _cylinder(lp, lv, size, limit, bounded, state, grazing):  # pragma: no cover
    radius, half = size[0], size[1]
    for side in (-1.0, 1.0):
        x, in_plane, away = _face(side * half - lp[2], lv[2], grazing)
        p0, p1 = lp[0] + x * lv[0], lp[1] + x * lv[1]
        within = _at_least(radius**2, p0 * p0 + p1 * p1, grazing)
        state = _tally(
            state, bounded, _faces_or_skip(_hit(within, x, limit, grazing), in_plane, away)
        )
    return _round_side(lp, lv, radius, half, limit, bounded, state, grazing)


@_jit
def _box(lp, lv, size, limit, bounded, state, grazing):  # pragma: no cover
    for axis in range(3):
        j, k = (1, 2) if axis == 0 else ((0, 2) if axis == 1 else (0, 1))
        for side in (-1.0, 1.0):
            x, in_plane, away = _face(side * size[axis] - lp[axis], lv[axis], grazing)
            within = _and(
                _at_least(size[j], abs(lp[j] + x * lv[j]), grazing),
                _at_least(size[k], abs(lp[k] + x * lv[k]), grazing),
            )
            hit = _faces_or_skip(_hit(within, x, limit, grazing), in_plane, away)
            state = _tally(state, bounded, hit)
    return state


@_jit
def _check(
    frames,
    origins,
    targets,
    clearance,
    types,
    sizes,
    radii_sq,
    frame_index,
    local_pos,
    local_mat,
    static_pos,
    static_mat,
    grazing,
    blocked,
    unsure,
):  # pragma: no cover
    """``blocked`` and ``unsure`` (M, k) of ``SightLines.check`` (its arguments, the
    geoms' constants: type, size, bounding radius squared, DH frame or -1 for a static
    geom, pose in that frame, static world pose; and the ``grazing`` margin)."""
    n_geoms = types.shape[0]
    pos, rot = np.empty((n_geoms, 3)), np.empty((n_geoms, 3, 3))
    vec, offset, lp, lv = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for m in range(targets.shape[0]):
        for g in range(n_geoms):
            f = frame_index[g]
            if f < 0:
                pos[g] = static_pos[g]
                rot[g] = static_mat[g]
                continue
            for r in range(3):
                pos[g, r] = frames[m, f, r, 3]
                for c in range(3):
                    pos[g, r] += frames[m, f, r, c] * local_pos[g, c]
                    rot[g, r, c] = (
                        frames[m, f, r, 0] * local_mat[g, 0, c]
                        + frames[m, f, r, 1] * local_mat[g, 1, c]
                        + frames[m, f, r, 2] * local_mat[g, 2, c]
                    )
        for k in range(targets.shape[1]):
            length = 0.0
            for r in range(3):
                vec[r] = targets[m, k, r] - origins[m, r]
                length += vec[r] * vec[r]
            length = math.sqrt(length)
            for r in range(3):
                vec[r] /= length
            limit = length - clearance
            state = (False, False)
            for g in range(n_geoms):
                b, c = 0.0, 0.0
                for r in range(3):
                    offset[r] = origins[m, r] - pos[g, r]
                    b += vec[r] * offset[r]
                    c += offset[r] * offset[r]
                c -= radii_sq[g]
                det = b * b - c
                root = math.sqrt(max(det, 0.0))
                sphere = _and(_at_least(det, 0.0, grazing), _at_least(root - b, 0.0, grazing))
                kind = types[g]
                if kind != PLANE and (sphere[1] or -b - root > limit + grazing):
                    continue  # the bounding sphere is missed, or begins past the limit
                for i in range(3):
                    lp[i] = rot[g, 0, i] * offset[0] + rot[g, 1, i] * offset[1]
                    lp[i] += rot[g, 2, i] * offset[2]
                    lv[i] = rot[g, 0, i] * vec[0] + rot[g, 1, i] * vec[1] + rot[g, 2, i] * vec[2]
                if kind == PLANE:
                    state = _plane(lp, lv, sizes[g], limit, (True, False), state, grazing)
                elif kind == CAPSULE:
                    state = _capsule(lp, lv, sizes[g], limit, sphere, state, grazing)
                elif kind == CYLINDER:
                    state = _cylinder(lp, lv, sizes[g], limit, sphere, state, grazing)
                else:
                    state = _box(lp, lv, sizes[g], limit, sphere, state, grazing)
            blocked[m, k] = state[0]
            unsure[m, k] = state[1] and not state[0]


def available() -> bool:
    """True when numba is installed (the compiled line of sight can run)."""
    return numba is not None


def check(
    frames: np.ndarray,
    origins: np.ndarray,
    targets: np.ndarray,
    clearance: float,
    geoms: dict[str, np.ndarray],
    grazing: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(blocked, unsure), each (M, k) bool, of the rays from ``origins`` (M, 3) to
    ``targets`` (M, k, 3) (world, m) with the arm at DH ``frames`` (M, n + 1, 4, 4);
    ``geoms``: the cast geoms' constants (``SightLines._compiled_constants``); ``grazing``:
    the margin of every test of a hit (m, or m^2). RuntimeError without numba."""
    if numba is None:
        raise RuntimeError('the compiled line of sight needs numba: pip install "pkm-gym[fast]"')
    shape = targets.shape[:2]
    blocked, unsure = np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
    _check(
        np.ascontiguousarray(frames, dtype=float),
        np.ascontiguousarray(origins, dtype=float),
        np.ascontiguousarray(targets, dtype=float),
        float(clearance),
        geoms["types"],
        geoms["sizes"],
        geoms["radii_sq"],
        geoms["frame_index"],
        geoms["local_pos"],
        geoms["local_mat"],
        geoms["static_pos"],
        geoms["static_mat"],
        float(grazing),
        blocked,
        unsure,
    )
    return blocked, unsure
