"""Pinhole camera: the report's Euler form, MuJoCo's camera, analytic Jacobians vs finite
differences, and projections vs centroids detected in MuJoCo's rendered frames."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pkm_gym.camera import PinholeCamera, euler_zxz, focal_from_fovy
from pkm_gym.features import detect_markers
from pkm_gym.model_view import CAMERA_ALIASES
from pkm_gym.rendering import open_renderer, render_frame, set_render_quality
from pkm_gym.sensor import Sensor
from pkm_gym.tasks import sample_viewed_configuration


def test_euler_matrix_is_the_reports() -> None:
    phi, theta, psi = 0.3, -1.1, 2.0
    c, s = np.cos, np.sin
    # Section 2.1.2 of the report, entry by entry.
    report = np.array(
        [
            [
                c(phi) * c(psi) - s(phi) * c(theta) * s(psi),
                -c(phi) * s(psi) - s(phi) * c(theta) * c(psi),
                s(phi) * s(theta),
            ],
            [
                s(phi) * c(psi) + c(phi) * c(theta) * s(psi),
                -s(phi) * s(psi) + c(phi) * c(theta) * c(psi),
                -c(phi) * s(theta),
            ],
            [s(theta) * s(psi), s(theta) * c(psi), c(theta)],
        ]
    )
    np.testing.assert_allclose(euler_zxz(phi, theta, psi), report, atol=1e-15)


def test_report_camera_projects_with_f_over_z() -> None:
    cam = PinholeCamera.from_report_euler(0.1, -0.2, 3.0, 0.3, 0.4, -0.5, 500.0, 640, 480)
    point = np.array([[0.2, 0.5, -0.1]])
    m = euler_zxz(0.3, 0.4, -0.5) @ point[0] + [0.1, -0.2, 3.0]
    pixels, depth = cam.project(point)
    np.testing.assert_allclose(pixels[0], [500 * m[0] / m[2] + 320, 500 * m[1] / m[2] + 240])
    assert depth[0] == pytest.approx(m[2])


def test_camera_from_mujoco_matches_mujoco_matrices(robot, model_and_data) -> None:
    model, data = model_and_data
    mujoco.mj_forward(model, data)
    for name in ("fixed_cam", "wrist_cam"):
        cam = PinholeCamera.from_mujoco(model, data, name, 640, 480)
        cam_id = model.camera(name).id
        # The optical centre maps to the camera origin; MuJoCo's -z axis is the view axis.
        np.testing.assert_allclose(cam.to_camera(data.cam_xpos[cam_id][None])[0], 0, atol=1e-12)
        view_axis = -data.cam_xmat[cam_id].reshape(3, 3)[:, 2]
        ahead = cam.to_camera((data.cam_xpos[cam_id] + view_axis)[None])[0]
        np.testing.assert_allclose(ahead, [0, 0, 1], atol=1e-12)
        assert cam.f == pytest.approx(240 / np.tan(np.radians(model.cam_fovy[cam_id]) / 2))
    with pytest.raises(ValueError, match="fixed_cam"):
        PinholeCamera.from_mujoco(model, data, "nope", 640, 480)


def test_point_jacobian_matches_finite_differences() -> None:
    cam = PinholeCamera(640, 480, focal_from_fovy(45, 480), 320, 240, np.eye(3), np.zeros(3))
    points = np.array([[0.3, -0.2, 2.0], [-0.5, 0.4, 1.2], [0.0, 0.0, 3.0]])
    jac = cam.point_jacobian(points)
    h = 1e-6
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = h
        numeric = (
            cam.project_camera_points(points + step) - cam.project_camera_points(points - step)
        ) / (2 * h)
        np.testing.assert_allclose(jac[:, :, axis], numeric, rtol=1e-6, atol=1e-6)


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def _seen_after_camera_motion(points: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Fixed points in the frame of a camera displaced by the twist (v, w) (camera
    frame): X' = exp(-[w]) (X - v), to second order in w."""
    v, w = twist[:3], twist[3:]
    rot = np.eye(3) - _skew(w) + 0.5 * (_skew(w) @ _skew(w))
    return (points - v) @ rot.T


def test_interaction_matrix_matches_finite_differences() -> None:
    cam = PinholeCamera(640, 480, 600.0, 320, 240, np.eye(3), np.zeros(3))
    points = np.array([[0.3, -0.2, 2.0], [-0.5, 0.4, 1.2]])
    jac = cam.interaction_matrix(points)
    h = 1e-6
    for k in range(6):
        twist = np.zeros(6)
        twist[k] = h
        numeric = (
            cam.project_camera_points(_seen_after_camera_motion(points, twist))
            - cam.project_camera_points(_seen_after_camera_motion(points, -twist))
        ) / (2 * h)
        np.testing.assert_allclose(jac[:, :, k], numeric, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("camera", ["fixed_cam", "wrist_cam"])
def test_projection_lands_on_detected_centroid(robot, model_and_data, camera) -> None:
    model, data = model_and_data
    sensor = Sensor.for_view(robot.name, CAMERA_ALIASES[camera], (640, 480))
    sites, hidden = sensor.points.sites, sensor.points.hidden_groups
    rng = np.random.default_rng(6)
    errors, detected, total = [], 0, 0
    set_render_quality(model, video=False)
    with open_renderer(model, 640, 480) as renderer:
        for _ in range(20):
            sample_viewed_configuration(sensor, data, rng, (robot.q_min, robot.q_max))
            detection = detect_markers(render_frame(renderer, data, camera, hidden))
            sensor.fix_camera(data)
            projected, _ = sensor.project_data(data)
            total += len(sites)
            detected += int(detection.visible.sum())
            errors.extend(
                np.linalg.norm(detection.centroids - projected, axis=1)[detection.visible]
            )
    errors = np.array(errors)
    print(
        f"{robot.name} {camera}: median {np.median(errors):.3f} px, 90th percentile "
        f"{np.percentile(errors, 90):.3f} px, {detected}/{total} detected"
    )
    assert detected >= 0.9 * total
    assert np.median(errors) < 0.5
