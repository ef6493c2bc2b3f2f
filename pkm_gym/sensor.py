"""The report's perceptual map as one object: joint angles -> image features of a view.

A ``Sensor`` knows the tracked points of a view (hand markers for eye-to-hand, scene
landmarks for eye-in-hand), the pinhole camera that sees them, and how to turn either
MuJoCo's poses (one arm, the env's step) or joint angles (a batch of arms, through the DH
chain of ``pkm_gym.kinematics``) into pixels, depths and visibility; it adds pixel noise,
names the marker colours a detector tracks (``colours``; the tracker is
``envs.occlusion.detect_tracked``), and gives the exact feature Jacobian.
Every projection of points in pkm-gym goes through here. Units: m, rad, px; pixels x
right, y down, origin at the top-left pixel corner (``pkm_gym.camera``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from pkm_gym.assets import load_model
from pkm_gym.camera import (
    MUJOCO_TO_OPTICAL_AXES,
    PinholeCamera,
    focal_from_fovy,
    world_to_camera,
)
from pkm_gym.image_jacobian import image_jacobian
from pkm_gym.kinematics import Robot, forward_kinematics
from pkm_gym.mjcf_builder import GROUP_FAR_LANDMARK, GROUP_LANDMARKS, GROUP_MARKERS
from pkm_gym.registry import EYE_TO_HAND, MARKER_COLOURS, View, get_view
from pkm_gym.robots import get_robot


@dataclass(frozen=True)
class TrackedPoints:
    """The sites whose image points are a view's features: their MJCF names, whether they
    ride on the hand (markers) or stay in the world (landmarks), and the geom groups left
    out of feature frames (the other view's points)."""

    sites: tuple[str, ...]
    in_hand: bool
    hidden_groups: tuple[int, ...]

    @property
    def count(self) -> int:
        """Number of points k (the features are 2k pixel coordinates)."""
        return len(self.sites)


def tracked_points(view: View, n_points: int, landmarks: str = "board") -> TrackedPoints:
    """The points ``view`` tracks: ``n_points`` hand markers (or the frame 6 origin ``ee``
    when ``n_points == 1``), the board landmarks, or the far landmark."""
    if view == EYE_TO_HAND:
        sites = ("ee",) if n_points == 1 else tuple(f"marker{i}" for i in range(n_points))
        return TrackedPoints(sites, True, (GROUP_LANDMARKS, GROUP_FAR_LANDMARK))
    if landmarks == "far":
        return TrackedPoints(("landmark_far",), False, (GROUP_MARKERS, GROUP_LANDMARKS))
    sites = tuple(f"landmark{i}" for i in range(n_points))
    return TrackedPoints(sites, False, (GROUP_MARKERS, GROUP_FAR_LANDMARK))


def camera_in_body(model: mujoco.MjModel, cam_id: int) -> np.ndarray:
    """4x4 pose of a camera's optical frame (z forward, y down) in its body's frame."""
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.cam_quat[cam_id])
    pose = np.eye(4)
    pose[:3, :3] = rotation.reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    pose[:3, 3] = model.cam_pos[cam_id]
    return pose


@dataclass(frozen=True)
class ChainArrays:
    """A sensor's constant inputs to the compiled kernels (``pkm_gym.compiled.view_prefilter``,
    ``pkm_gym.compiled.step``), float64 and contiguous: the DH rows (n, 4) (a m, cos
    alpha, sin alpha, d m), DH frame 0 in the world (4, 4), the optical frame in frame n
    (4, 4), the fixed camera's [R | t] (3, 4) or (0, 4) for the wrist camera, and the
    points (k, 3) m, in frame n when ``in_hand``, else in the world."""

    dh: np.ndarray
    base: np.ndarray
    cam_in_hand: np.ndarray
    fixed: np.ndarray
    points: np.ndarray
    in_hand: bool


class Sensor:
    """One view of one arm: tracked points and their colours, camera, projection,
    visibility, noise and the exact feature Jacobian (see the module doc).

    The fixed camera's pose is read at ``fix_camera`` (after any randomisation of the
    model's camera); the wrist camera's pose follows the hand."""

    def __init__(
        self,
        robot: Robot,
        model: mujoco.MjModel,
        view: View,
        points: TrackedPoints,
        image_size: tuple[int, int],
        pixel_noise: float = 0.0,
    ) -> None:
        self.robot, self.model, self.view, self.points = robot, model, view, points
        self.image_size = image_size
        self.pixel_noise = float(pixel_noise)
        self.camera_name = view.mjcf_camera
        self.cam_id = model.camera(self.camera_name).id
        self.site_ids = [model.site(name).id for name in points.sites]
        first, last = self.site_ids[0], self.site_ids[-1]
        contiguous = self.site_ids == list(range(first, last + 1))
        self._site_rows = slice(first, last + 1) if contiguous else self.site_ids
        width, height = image_size
        self._fovy = float(model.cam_fovy[self.cam_id])
        self.focal = focal_from_fovy(self._fovy, height)
        self.image_corner = np.array([float(width), float(height)])
        self.principal_point = self.image_corner / 2.0
        self._focal, self._centre = float(self.focal), self.principal_point.tolist()
        self.intrinsics = np.array(
            [
                [self.focal, 0.0, self.principal_point[0]],
                [0.0, self.focal, self.principal_point[1]],
                [0.0, 0.0, 1.0],
            ]
        )
        self.camera_in_hand = camera_in_body(model, self.cam_id)
        # Site positions: in frame 6 for hand markers, in the world for landmarks (m).
        self.points_local = model.site_pos[self.site_ids].copy()
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        self.points_world = data.site_xpos[self.site_ids].copy()
        self.colours = MARKER_COLOURS[: points.count]
        self._camera_moves = not points.in_hand  # landmarks: the camera rides the hand
        self.fixed_camera: PinholeCamera | None = None
        self._fixed_view: tuple[np.ndarray, np.ndarray] | None = None
        self._fixed_frame: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def for_view(cls, robot_name: str, view_name: str, image_size: tuple[int, int]) -> Sensor:
        """The sensor of a view (``eye_to_hand`` or ``eye_in_hand``) of a registered
        robot's model, tracking all four markers or board landmarks."""
        view = get_view(view_name)
        robot = get_robot(robot_name)
        return cls(robot, load_model(robot.name), view, tracked_points(view, 4), image_size)

    # ----- camera ------------------------------------------------------------------------
    def fix_camera(self, data: mujoco.MjData) -> None:
        """Read the fixed camera's pose from ``data`` (after ``mj_camlight``); no-op for
        the wrist camera, whose pose follows the hand."""
        self.fixed_camera, self._fixed_view, self._fixed_frame = None, None, None
        if self.view != EYE_TO_HAND:
            return
        self.fixed_camera = PinholeCamera.from_mujoco(
            self.model, data, self.camera_name, *self.image_size
        )
        projection = self.intrinsics @ self.fixed_camera.rotation
        self._fixed_view = (projection.T.copy(), self.intrinsics @ self.fixed_camera.translation)
        axes = self.fixed_camera.rotation.T.copy()
        self._fixed_frame = (axes, -axes @ self.fixed_camera.translation)

    def camera_at(self, data: mujoco.MjData) -> PinholeCamera:
        """The camera model at ``data``'s pose (the fixed one once ``fix_camera`` ran)."""
        if self.fixed_camera is not None:
            return self.fixed_camera
        return PinholeCamera.from_mujoco(self.model, data, self.camera_name, *self.image_size)

    @property
    def moves_with_hand(self) -> bool:
        """True for the wrist camera: its pose must be refreshed after every move."""
        return self._fixed_view is None

    # ----- projection ---------------------------------------------------------------------
    def project_data(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (k, 2) and depths (k,) of the tracked points at MuJoCo's current poses
        (``data`` after ``mj_kinematics`` and, for the wrist camera, ``mj_camlight``).
        Fixed camera: homogeneous pixels [Z u, Z v, Z] = p @ (K R)^T + K t. Wrist camera:
        optical-frame points ((p - c) @ R_mj) * (1, -1, -1), R_mj the MuJoCo camera frame
        (x right, y up, z back) in world axes, c its centre."""
        points = data.site_xpos[self._site_rows]
        if self._fixed_view is not None:
            projection_t, offset = self._fixed_view
            homogeneous = points @ projection_t + offset
            depths = homogeneous[:, 2]
            if depths.min() > 0:
                return homogeneous[:, :2] / homogeneous[:, 2:], depths
            with np.errstate(divide="ignore", invalid="ignore"):
                return homogeneous[:, :2] / homogeneous[:, 2:], depths
        rotation_t = data.cam_xmat[self.cam_id].reshape(3, 3) * MUJOCO_TO_OPTICAL_AXES
        return self._project_optical((points - data.cam_xpos[self.cam_id]) @ rotation_t)

    def pixels_data(self, data: mujoco.MjData) -> list[float] | None:
        """``project_data``'s pixels as one flat list ``[x0, y0, x1, y1, ...]`` of Python
        floats, px, equal to them bit for bit (the same matrix product, then the same
        divisions and sums one float at a time: on 4 points cheaper than numpy's calls);
        None when a point is not in front of the camera (depth <= 0)."""
        points = data.site_xpos[self._site_rows]
        flat: list[float] = []
        if self._fixed_view is not None:
            projection_t, offset = self._fixed_view
            for x, y, z in (points @ projection_t + offset).tolist():
                if z <= 0.0:
                    return None
                flat += (x / z, y / z)
            return flat
        rotation_t = data.cam_xmat[self.cam_id].reshape(3, 3) * MUJOCO_TO_OPTICAL_AXES
        optical = (points - data.cam_xpos[self.cam_id]) @ rotation_t
        focal, (cx, cy) = self._focal, self._centre
        for x, y, z in optical.tolist():
            if z <= 0.0:
                return None
            flat += (focal * x / z + cx, focal * y / z + cy)
        return flat

    def project_reference(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The same numbers as ``project_data`` (to rounding) through the reference
        ``PinholeCamera.project``, the one checked against detected centroids."""
        return self.camera_at(data).project(data.site_xpos[self.site_ids])

    def _project_optical(self, camera_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (..., 2) and depths (...) of points (..., 3) in the optical frame."""
        depths = camera_points[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            pixels = self.focal * camera_points[..., :2] / depths[..., None] + self.principal_point
        return pixels, depths

    def project_q(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, k, 2) and depths (N, k) of the tracked points for a batch of joint
        configurations ``q`` (N, 6) rad, through the DH chain (the same numbers as
        MuJoCo's poses to ~1e-15 m). The fixed camera must have been fixed."""
        pixels, depths, _ = self.view_q(q)
        return pixels, depths

    def view_q(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``project_q`` and the camera centres' heights above the floor (N,), m."""
        hands = self.robot.base_in_world @ forward_kinematics(self.robot, q)[:, -1]
        if self.points.in_hand:
            world = (hands[:, :3, :3] @ self.points_local.T).transpose(0, 2, 1)
            world += hands[:, None, :3, 3]
        else:
            world = np.broadcast_to(self.points_world, (len(q), *self.points_world.shape))
        if self.view == EYE_TO_HAND:
            if self.fixed_camera is None:
                raise RuntimeError("fix_camera(data) must run before projecting")
            camera = self.fixed_camera
            pixels, depths = self._project_optical(world @ camera.rotation.T + camera.translation)
            height = (-camera.rotation.T @ camera.translation)[2]
            return pixels, depths, np.full(len(q), height)
        poses = hands @ self.camera_in_hand
        rotations, centres = poses[:, :3, :3], poses[:, :3, 3]
        optical = (world - centres[:, None]) @ rotations
        pixels, depths = self._project_optical(optical)
        return pixels, depths, centres[:, 2]

    def in_image(self, pixels: np.ndarray, depths: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Mask (..., k): in front of the camera and at least ``margin`` px inside."""
        return (
            (depths > 0)
            & np.all(pixels >= margin, axis=-1)
            & np.all(pixels <= self.image_corner - margin, axis=-1)
        )

    def in_view(
        self, data: mujoco.MjData, margin_px: float, min_depth: float, max_depth: float = np.inf
    ) -> bool:
        """Every tracked point at least ``margin_px`` inside the image and ``min_depth``
        to ``max_depth`` m in front of the camera at ``data``'s poses: the verdict of
        ``PinholeCamera.project`` and ``in_image`` (the same camera frame and matrix
        product, then the same divisions and comparisons per point on Python floats)."""
        rotation, translation = world_to_camera(data, self.cam_id)
        fovy = float(self.model.cam_fovy[self.cam_id])
        width, height = self.image_size
        focal = self._focal if fovy == self._fovy else float(focal_from_fovy(fovy, height))
        low, right, bottom = margin_px, width - margin_px, height - margin_px
        centre_x, centre_y = width / 2.0, height / 2.0
        for x, y, z in (data.site_xpos[self._site_rows] @ rotation.T + translation).tolist():
            if not (z > 0 and min_depth <= z <= max_depth):
                return False
            if not (low <= focal * x / z + centre_x <= right):
                return False
            if not (low <= focal * y / z + centre_y <= bottom):
                return False
        return True

    def discs_apart(self, data: mujoco.MjData) -> bool:
        """No two tracked points' discs overlap in the image at ``data``'s poses: each a
        sphere of its site's radius, f r / Z px across at depth Z."""
        pixels, depths = self.project_reference(data)
        radii = self.focal * self.model.site_size[self.site_ids, 0] / depths
        gaps = np.linalg.norm(pixels[:, None] - pixels[None], axis=-1)
        reach = radii[:, None] + radii[None]
        apart = gaps >= reach
        np.fill_diagonal(apart, True)
        return bool(apart.all())

    # ----- measurement ------------------------------------------------------------------
    def add_noise(self, pixels: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``pixels`` plus zero-mean Gaussian noise of ``pixel_noise`` px (none at 0)."""
        if self.pixel_noise > 0:
            return pixels + rng.normal(0.0, self.pixel_noise, pixels.shape)
        return pixels

    def add_noise_flat(self, pixels: list[float], rng: np.random.Generator) -> list[float]:
        """``add_noise`` of pixels as ``pixels_data`` lists them: the same draws (one
        (k, 2) array) and the same sums."""
        if self.pixel_noise > 0:
            noise = rng.normal(0.0, self.pixel_noise, (len(pixels) // 2, 2)).ravel().tolist()
            return [pixel + error for pixel, error in zip(pixels, noise, strict=True)]
        return pixels

    # ----- exact Jacobian (privileged) ---------------------------------------------------
    def jacobian(self, q: np.ndarray, data: mujoco.MjData | None = None) -> np.ndarray:
        """Exact Jacobian (2k, n), px/rad, of the model features with respect to every
        joint at ``q`` (rad, one per joint): ``jacobian_q`` of one configuration."""
        return self.jacobian_q(np.asarray(q, dtype=float)[None], data)[0]

    def jacobian_q(self, q: np.ndarray, data: mujoco.MjData | None = None) -> np.ndarray:
        """Exact Jacobians (N, 2k, n), px/rad, of the model features with respect to
        every joint for a batch of configurations ``q`` (N, n) rad, through the DH chain:
        joint i turns about the z axis of DH frame i-1 through its origin
        (``pkm_gym.image_jacobian``). ``data`` gives the fixed camera's pose when
        ``fix_camera`` has not run."""
        return self.jacobian_frames(self.chain_frames(q), data)

    def chain_arrays(self) -> ChainArrays:
        """``ChainArrays`` of this sensor; RuntimeError with the fixed camera before
        ``fix_camera``."""
        if self.view == EYE_TO_HAND:
            if self.fixed_camera is None:
                raise RuntimeError("fix_camera(data) must run before projecting")
            fixed = np.hstack([self.fixed_camera.rotation, self.fixed_camera.translation[:, None]])
        else:
            fixed = np.empty((0, 4))
        links = self.robot.links
        in_hand = bool(self.points.in_hand)
        return ChainArrays(
            dh=np.array([(k.a, math.cos(k.alpha), math.sin(k.alpha), k.d) for k in links]),
            base=np.ascontiguousarray(self.robot.base_in_world, dtype=float),
            cam_in_hand=np.ascontiguousarray(self.camera_in_hand, dtype=float),
            fixed=np.ascontiguousarray(fixed, dtype=float),
            points=np.ascontiguousarray(
                self.points_local if in_hand else self.points_world, dtype=float
            ),
            in_hand=in_hand,
        )

    def chain_frames(self, q: np.ndarray) -> np.ndarray:
        """World poses (N, n+1, 4, 4) of DH frames 0..n for a batch ``q`` (N, n) rad."""
        return self.robot.base_in_world @ forward_kinematics(self.robot, q)

    def jacobian_frames(self, frames: np.ndarray, data: mujoco.MjData | None = None) -> np.ndarray:
        """``jacobian_q`` (N, 2k, n) from the arms' ``chain_frames`` (N, n+1, 4, 4)."""
        hands = frames[:, -1]
        if self.points.in_hand:
            points = self.points_local @ np.swapaxes(hands[:, :3, :3], 1, 2)
            points += hands[:, None, :3, 3]
        else:
            points = self.points_world
        if self.view == EYE_TO_HAND:
            camera_axes, centre = self._fixed_optical_frame(data)
        else:
            poses = hands @ self.camera_in_hand
            camera_axes, centre = poses[:, :3, :3], poses[:, :3, 3]
        axes, origins = frames[:, :-1, :3, 2], frames[:, :-1, :3, 3]
        return image_jacobian(
            axes, origins, points, camera_axes, centre, self.focal, self._camera_moves
        )

    def jacobian_data(self, data: mujoco.MjData) -> np.ndarray:
        """``jacobian`` (2k, n) at ``data``'s poses (after ``mj_kinematics`` and, for the
        wrist camera, ``mj_camlight``), from the joint axes and anchors, sites and camera
        MuJoCo's kinematics already hold: no forward kinematics of its own."""
        if self._fixed_frame is not None:
            camera_axes, centre = self._fixed_frame
        else:  # the wrist camera, or the fixed one before fix_camera
            camera_axes = data.cam_xmat[self.cam_id].reshape(3, 3) * MUJOCO_TO_OPTICAL_AXES
            centre = data.cam_xpos[self.cam_id]
        joints = self.robot.n_joints  # the arm's joints are the model's first ones
        return image_jacobian(
            data.xaxis[:joints],
            data.xanchor[:joints],
            data.site_xpos[self._site_rows],
            camera_axes,
            centre,
            self.focal,
            self._camera_moves,
        )

    def _fixed_optical_frame(self, data: mujoco.MjData | None) -> tuple[np.ndarray, np.ndarray]:
        """The fixed camera's optical axes (3, 3; columns, world) and centre (3,), m:
        the pose ``fix_camera`` read, else ``data``'s."""
        if self._fixed_frame is not None:
            return self._fixed_frame
        if data is None:
            raise RuntimeError("fix_camera(data) must run before the Jacobian, or pass data")
        axes = self.camera_at(data).rotation.T
        return axes, data.cam_xpos[self.cam_id].copy()
