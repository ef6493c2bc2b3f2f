"""Line of sight for a batch of arm configurations, in numpy: MuJoCo's ray casts against
the arm's and the scene's primitive geoms, done for many rays at once.

``mujoco.mj_ray`` casts one ray through every geom it can see (visible, in a shown
group) and returns the nearest hit. ``SightLines`` re-does that for M configurations
and k points each: the geoms' world poses from the batched DH chain (the arm's bodies
are its DH frames, checked against MuJoCo's at construction) and the scene's from
MuJoCo, then, per ray and geom, the same candidate hits as MuJoCo's ``ray_plane``,
``ray_capsule``, ``ray_cylinder`` and ``ray_box`` (src/engine/engine_ray.c, MuJoCo
3.x/4.x: the bounding-sphere test, each face, cap and side, each acceptance test). A
ray to a point is blocked when a hit lies before ``clearance`` m short of the point,
as ``pkm_gym.tasks.unoccluded`` decides with mj_ray.

Every test that decides a hit is made with a margin of ``GRAZING`` (m, or m^2 for the
squared lengths of a discriminant or a radius): a ray on which one of them falls within
the margin of its bound grazes a geom (or ends within the margin of the clearance), and
is reported ``unsure`` rather than decided. Elsewhere the numpy verdict equals MuJoCo's
whatever the rounding of either (both are within about 1e-15 m of each other), so a
caller that casts mj_ray for the unsure rays alone gets MuJoCo's answer exactly
(``benchmarks/checks/line_of_sight.py`` counts disagreements and unsure rays).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

import pkm_gym.compiled.line_of_sight as compiled_sight
from pkm_gym.kinematics import Robot, forward_kinematics

MINVAL = 1e-15  # mjMINVAL, mujoco/include/mujoco/mjtype.h: the least denominator
GRAZING = 1e-9  # m (m^2 for squared lengths): the margin of every test of a hit
SLANT = 1e-12  # a ray closer than this (rad) to parallel with a face or an axis: unsure
N_GROUPS = 6  # mjNGROUP
_GEOM = mujoco.mjtGeom
PLANE, CAPSULE, CYLINDER, BOX = (
    int(kind)
    for kind in (_GEOM.mjGEOM_PLANE, _GEOM.mjGEOM_CAPSULE, _GEOM.mjGEOM_CYLINDER, _GEOM.mjGEOM_BOX)
)


@dataclass(frozen=True)
class Verdict:
    """Per ray: ``blocked`` for certain, and ``unsure`` (grazing; neither blocked nor
    clear for certain). A ray neither blocked nor unsure is clear."""

    blocked: np.ndarray
    unsure: np.ndarray


class _Tri:
    """A three-valued truth array: ``yes`` and ``no`` certain, neither unsure."""

    def __init__(self, yes: np.ndarray, no: np.ndarray) -> None:
        self.yes, self.no = yes, no

    def __and__(self, other: _Tri) -> _Tri:
        return _Tri(self.yes & other.yes, self.no | other.no)

    def __invert__(self) -> _Tri:
        return _Tri(self.no, self.yes)


def _at_least(a: np.ndarray, b: np.ndarray | float, margin: float | None = None) -> _Tri:
    """``a >= b``: certain beyond ``margin`` (default ``GRAZING``) on either side,
    unsure within it."""
    margin = GRAZING if margin is None else margin
    gap = a - b
    return _Tri(gap >= margin, gap < -margin)


def _quad(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[_Tri, np.ndarray, np.ndarray]:
    """MuJoCo's ``ray_quad`` on a x^2 + 2 b x + c = 0: whether real roots exist (the
    discriminant b^2 - a c >= 0, ``a`` above MINVAL) and the roots x0 <= x1."""
    det = b * b - a * c
    real = _at_least(det, 0.0) & _at_least(a, MINVAL, SLANT)
    root = np.sqrt(np.maximum(det, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(a > 0, a, 1.0)
        return real, (-b - root) / safe, (-b + root) / safe


def _face(
    numerator: np.ndarray, direction: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the ray meets a face plane, x = numerator / direction, with a mask of rays
    too close to parallel with it (unsure unless far from the plane) and one of rays
    that never reach it within any distance that matters."""
    slanted = np.abs(direction) < SLANT
    with np.errstate(divide="ignore", invalid="ignore"):
        x = numerator / np.where(slanted, 1.0, direction)
    in_plane = slanted & (np.abs(numerator) < GRAZING)
    return x, in_plane, slanted & ~in_plane


def _hit(conditions: _Tri, x: np.ndarray, limit: np.ndarray) -> _Tri:
    """A candidate hit at x that MuJoCo accepts (``conditions``, x >= 0) before ``limit``."""
    return conditions & _at_least(x, 0.0) & _at_least(limit, x)


def _faces_or_skip(hit: _Tri, in_plane: np.ndarray, away: np.ndarray) -> _Tri:
    """``hit`` with rays parallel to the face set: unsure in its plane, else no hit."""
    return _Tri(hit.yes & ~in_plane & ~away, (hit.no & ~in_plane) | away)


def _plane(lp: np.ndarray, lv: np.ndarray, size: np.ndarray, limit: np.ndarray) -> list[_Tri]:
    """``ray_plane``: the front face (local z up), within the rectangle where sized."""
    x, in_plane, away = _face(-lp[:, 2], lv[:, 2])
    facing = _at_least(-lv[:, 2], MINVAL, SLANT)
    conditions = facing
    for axis in (0, 1):
        inside = _at_least(size[:, axis], np.abs(lp[:, axis] + x * lv[:, axis]))
        sized = size[:, axis] > 0
        conditions = conditions & _Tri(inside.yes | ~sized, inside.no & sized)
    return [_faces_or_skip(_hit(conditions, x, limit), in_plane, away)]


def _round_side(lp, lv, radius, half, limit) -> list[_Tri]:
    """The round side of a capsule or cylinder: MuJoCo takes the smaller non-negative
    root of the infinite cylinder and keeps it between the flat sides."""
    a = lv[:, 0] ** 2 + lv[:, 1] ** 2
    b = lv[:, 0] * lp[:, 0] + lv[:, 1] * lp[:, 1]
    c = lp[:, 0] ** 2 + lp[:, 1] ** 2 - radius**2
    real, x0, x1 = _quad(a, b, c)
    first = _at_least(x0, 0.0)
    hits = []
    for x, chosen in ((x0, first), (x1, ~first)):
        between = _at_least(half, np.abs(lp[:, 2] + x * lv[:, 2]))
        hits.append(_hit(real & chosen & between, x, limit))
    return hits


def _capsule(lp, lv, size, limit) -> list[_Tri]:
    """``ray_capsule``: the round side and the two hemispherical caps (both roots of
    each cap's sphere, on its own half)."""
    radius, half = size[:, 0], size[:, 1]
    hits = _round_side(lp, lv, radius, half, limit)
    a = np.einsum("ij,ij->i", lv, lv)
    for side in (1.0, -1.0):
        centre = lp - np.stack([0 * half, 0 * half, side * half], axis=1)
        b = np.einsum("ij,ij->i", lv, centre)
        c = np.einsum("ij,ij->i", centre, centre) - radius**2
        real, x0, x1 = _quad(a, b, c)
        for x in (x0, x1):
            height = lp[:, 2] + x * lv[:, 2]
            half_sphere = _at_least(side * height, half)
            hits.append(_hit(real & half_sphere, x, limit))
    return hits


def _cylinder(lp, lv, size, limit) -> list[_Tri]:
    """``ray_cylinder``: the two flat discs and the round side."""
    radius, half = size[:, 0], size[:, 1]
    hits = []
    for side in (-1.0, 1.0):
        x, in_plane, away = _face(side * half - lp[:, 2], lv[:, 2])
        p0, p1 = lp[:, 0] + x * lv[:, 0], lp[:, 1] + x * lv[:, 1]
        within = _at_least(radius**2, p0 * p0 + p1 * p1)
        hits.append(_faces_or_skip(_hit(within, x, limit), in_plane, away))
    return hits + _round_side(lp, lv, radius, half, limit)


def _box(lp, lv, size, limit) -> list[_Tri]:
    """``ray_box``: each of the six faces, within its rectangle."""
    hits = []
    for axis, (j, k) in enumerate(((1, 2), (0, 2), (0, 1))):
        for side in (-1.0, 1.0):
            x, in_plane, away = _face(side * size[:, axis] - lp[:, axis], lv[:, axis])
            within = _at_least(size[:, j], np.abs(lp[:, j] + x * lv[:, j])) & _at_least(
                size[:, k], np.abs(lp[:, k] + x * lv[:, k])
            )
            hits.append(_faces_or_skip(_hit(within, x, limit), in_plane, away))
    return hits


TESTS = {PLANE: _plane, CAPSULE: _capsule, CYLINDER: _cylinder, BOX: _box}


def cast_geoms(model: mujoco.MjModel, hidden_groups: tuple[int, ...]) -> np.ndarray:
    """Ids of the geoms ``mj_ray`` tests with the groups other than ``hidden_groups``
    shown, static geoms included (its ``ray_eliminate``: not transparent by colour or
    material, in a shown group)."""
    shown = np.ones(N_GROUPS, dtype=bool)
    shown[list(hidden_groups)] = False
    ids = []
    for geom in range(model.ngeom):
        material = model.geom_matid[geom]
        alpha = model.mat_rgba[material, 3] if material >= 0 else model.geom_rgba[geom, 3]
        if alpha != 0 and shown[min(N_GROUPS - 1, max(0, model.geom_group[geom]))]:
            ids.append(geom)
    return np.array(ids, dtype=int)


class SightLines:
    """The line of sight of one arm's model for batches of configurations (module doc).
    ``hidden_groups``: the geom groups left out of the casts (as in ``unoccluded``);
    ``compiled``: ``check`` in compiled code (None: where numba is installed)."""

    def __init__(
        self,
        robot: Robot,
        model: mujoco.MjModel,
        hidden_groups: tuple[int, ...],
        compiled: bool | None = None,
    ) -> None:
        if compiled and not compiled_sight.available():
            raise RuntimeError('compiled=True needs numba: pip install "pkm-gym[fast]"')
        compiled = compiled_sight.available() if compiled is None else compiled
        self.robot, self.model = robot, model
        geoms = cast_geoms(model, hidden_groups)
        for geom in geoms:
            if model.geom_type[geom] not in TESTS:
                raise ValueError(
                    f"geom {geom} is a {mujoco.mjtGeom(model.geom_type[geom]).name}: the "
                    "batched line of sight knows planes, capsules, cylinders and boxes"
                )
        self.geoms = geoms
        self.types = model.geom_type[geoms]
        self.sizes = model.geom_size[geoms].copy()
        self.radii_sq = np.array(
            [_bounding_sq(kind, size) for kind, size in zip(self.types, self.sizes, strict=True)]
        )
        self._frame_index, self._static = self._frame_of_each_geom(geoms)
        self._local_pos = model.geom_pos[geoms].copy()
        self._local_mat = np.array([_quat_to_matrix(model.geom_quat[g]) for g in geoms])
        self._local_mat = self._local_mat.reshape(-1, 3, 3)
        self._static_mat = np.zeros((len(geoms), 3, 3))
        self._static_mat[self._static["mask"]] = self._static["mat"]
        self._by_frame = [
            (int(frame), np.flatnonzero(self._frame_index == frame))
            for frame in np.unique(self._frame_index[self._frame_index >= 0])
        ]
        self._plane = self.types == PLANE
        self._compiled_geoms = self._compiled_constants() if compiled else None

    def _frame_of_each_geom(self, geoms: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The DH frame (0..n) of each geom's body, -1 for the scene's static bodies, and
        the static geoms' world poses; checks at a test configuration that each arm
        body's pose is its DH frame's (RuntimeError otherwise)."""
        model, robot = self.model, self.robot
        data = mujoco.MjData(model)
        q = np.linspace(-0.7, 0.9, robot.n_joints)
        data.qpos[: robot.n_joints] = q
        mujoco.mj_kinematics(model, data)
        frames = robot.base_in_world @ forward_kinematics(robot, q[None])[0]
        index = np.full(len(geoms), -1)
        for i, geom in enumerate(geoms):
            body = model.geom_bodyid[geom]
            if model.body_weldid[body] == 0:
                continue
            joint = model.body_jntadr[body]
            if model.body_jntnum[body] != 1 or joint >= robot.n_joints:
                raise RuntimeError(f"body {body} of geom {geom} is not one of the arm's links")
            index[i] = model.jnt_qposadr[joint] + 1
            pose = frames[index[i]]
            error = max(
                np.abs(pose[:3, 3] - data.xpos[body]).max(),
                np.abs(pose[:3, :3] - data.xmat[body].reshape(3, 3)).max(),
            )
            if error > 1e-9:
                raise RuntimeError(f"body {body} is not at DH frame {index[i]} ({error:.1e})")
        static = index < 0
        return index, {
            "mask": static,
            "pos": data.geom_xpos[geoms[static]].copy(),
            "mat": data.geom_xmat[geoms[static]].reshape(-1, 3, 3).copy(),
        }

    def frames(self, q: np.ndarray) -> np.ndarray:
        """The DH frames (M, n + 1, 4, 4) in the world at configurations ``q`` (M, n)."""
        return self.robot.base_in_world @ forward_kinematics(self.robot, q)

    def _positions(self, frames: np.ndarray) -> np.ndarray:
        """World positions (M, G, 3) of the cast geoms, m."""
        pos = np.empty((len(frames), len(self.geoms), 3))
        pos[:, self._static["mask"]] = self._static["pos"]
        for frame, geoms in self._by_frame:
            placed = frames[:, frame, :3, :3] @ self._local_pos[geoms].T + frames[:, frame, :3, 3:]
            pos[:, geoms] = placed.transpose(0, 2, 1)
        return pos

    def _rotations(self, frames: np.ndarray, rows: np.ndarray, geoms: np.ndarray) -> np.ndarray:
        """World rotations (P, 3, 3) of geoms ``geoms`` at configurations ``rows``."""
        frame = self._frame_index[geoms]
        moving = frame >= 0
        out = np.empty((len(rows), 3, 3))
        out[moving] = frames[rows[moving], frame[moving], :3, :3] @ self._local_mat[geoms[moving]]
        out[~moving] = self._static_mat[geoms[~moving]]
        return out

    def _compiled_constants(self) -> dict[str, np.ndarray]:
        """The cast geoms' constants as ``pkm_gym.compiled.line_of_sight.check`` takes
        them."""
        static_pos = np.zeros((len(self.geoms), 3))
        static_pos[self._static["mask"]] = self._static["pos"]
        return {
            "types": self.types.astype(np.int64),
            "sizes": np.ascontiguousarray(self.sizes, dtype=float),
            "radii_sq": self.radii_sq.astype(float),
            "frame_index": self._frame_index.astype(np.int64),
            "local_pos": np.ascontiguousarray(self._local_pos, dtype=float),
            "local_mat": np.ascontiguousarray(self._local_mat, dtype=float),
            "static_pos": static_pos,
            "static_mat": np.ascontiguousarray(self._static_mat, dtype=float),
        }

    def check(
        self, frames: np.ndarray, origins: np.ndarray, targets: np.ndarray, clearance: float
    ) -> Verdict:
        """Rays from ``origins`` (M, 3) to ``targets`` (M, k, 3) (world, m) with the arm
        at DH ``frames`` (M, n + 1, 4, 4; world, from ``frames``): blocked where a cast
        geom lies on the ray before ``clearance`` m short of the target; unsure where a
        ray grazes (module doc). In one compiled loop with ``compiled``
        (``pkm_gym.compiled.line_of_sight``), else ``check_numpy``."""
        if self._compiled_geoms is None:
            return self.check_numpy(frames, origins, targets, clearance)
        blocked, unsure = compiled_sight.check(
            frames, origins, targets, clearance, self._compiled_geoms, GRAZING
        )
        return Verdict(blocked, unsure)

    def check_numpy(
        self, frames: np.ndarray, origins: np.ndarray, targets: np.ndarray, clearance: float
    ) -> Verdict:
        """``check`` in numpy: the reference, and the path without numba."""
        ray = targets - origins[:, None]
        length = np.linalg.norm(ray, axis=-1)
        vec = ray / length[..., None]
        limit = length - clearance
        pos = self._positions(frames)
        offset = origins[:, None] - pos  # (M, G, 3)
        b = vec @ offset.transpose(0, 2, 1)  # (M, k, G)
        c = np.einsum("mgj,mgj->mg", offset, offset)[:, None] - self.radii_sq
        det = b * b - c
        root = np.sqrt(np.maximum(det, 0.0))
        # The bounding sphere: MuJoCo's first test (not for planes); a pair whose sphere
        # begins past the limit cannot block, since every hit lies within its sphere.
        sphere = _at_least(det, 0.0) & _at_least(root - b, 0.0)
        near = -b - root <= limit[..., None] + GRAZING
        m, k, g = np.nonzero(self._plane | (~sphere.no & near))
        ray_index = m * length.shape[1] + k
        blocked = np.zeros(length.size, dtype=bool)
        unsure = np.zeros(length.size, dtype=bool)
        for kind, test in TESTS.items():
            of_kind = self.types[g] == kind
            if not of_kind.any():
                continue
            mi, ki, gi, ri = m[of_kind], k[of_kind], g[of_kind], ray_index[of_kind]
            rotation = self._rotations(frames, mi, gi)
            lp = np.einsum("nji,nj->ni", rotation, offset[mi, gi])
            lv = np.einsum("nji,nj->ni", rotation, vec[mi, ki])
            if kind == PLANE:  # no bounding sphere
                bounded = _Tri(np.ones(len(mi), bool), np.zeros(len(mi), bool))
            else:
                bounded = _Tri(sphere.yes[mi, ki, gi], sphere.no[mi, ki, gi])
            for hit in test(lp, lv, self.sizes[gi], limit[mi, ki]):
                hit = bounded & hit
                blocked[ri[hit.yes]] = True
                unsure[ri[~hit.yes & ~hit.no]] = True
        blocked, unsure = blocked.reshape(length.shape), unsure.reshape(length.shape)
        return Verdict(blocked, unsure & ~blocked)


def _bounding_sq(kind: int, size: np.ndarray) -> float:
    """The squared radius (m^2) of MuJoCo's bounding-sphere test of a geom (none for a
    plane): (r + h)^2 for a capsule, r^2 + h^2 for a cylinder, |size|^2 for a box."""
    if kind == CAPSULE:
        return float((size[0] + size[1]) ** 2)
    if kind == CYLINDER:
        return float(size[0] ** 2 + size[1] ** 2)
    if kind == BOX:
        return float(size @ size)
    return 0.0


def _quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """3x3 rotation of a MuJoCo quaternion (w, x, y, z)."""
    matrix = np.zeros(9)
    mujoco.mju_quat2Mat(matrix, quat)
    return matrix.reshape(3, 3)
