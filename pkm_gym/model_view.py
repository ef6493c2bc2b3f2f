"""``pkm-gym render-model``: one frame of an arm from one camera, projected markers drawn."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import mujoco
import numpy as np

from pkm_gym.features import detect_markers
from pkm_gym.kinematics import check_q
from pkm_gym.registry import EYE_IN_HAND, MARKERS
from pkm_gym.rendering import open_renderer, render_frame, set_render_quality
from pkm_gym.robots import get_robot
from pkm_gym.sensor import Sensor
from pkm_gym.tasks import sample_viewed_configuration

# Display poses (deg) for the fixed camera: arm raised, wrist bent toward the camera.
DISPLAY_POSES_DEG = {
    "puma560": (30.0, -40.0, 160.0, 20.0, -50.0, 0.0),
    "js10": (30.0, -110.0, 190.0, 20.0, -50.0, 0.0),
}
#: Older camera names, still accepted: the MJCF camera of each view.
CAMERA_ALIASES = {"fixed_cam": "eye_to_hand", "wrist_cam": "eye_in_hand"}


def render_model_view(
    robot_name: str,
    camera: str,
    out: Path,
    q: np.ndarray | None = None,
    size: tuple[int, int] = (640, 480),
    seed: int = 0,
) -> str:
    """Render ``robot_name`` from ``camera`` at ``q`` (rad; default a display pose, or
    for the wrist camera a seeded configuration that sees every landmark), draw the
    projected points (circles) and the detected centroids (crosses), write the PNG
    ``out`` and return a one-paragraph summary with the projection errors in px."""
    robot = get_robot(robot_name)
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise ValueError(f"--out must be a .png file, got {out}")
    width, height = size
    if width < 16 or height < 16:
        raise ValueError(f"image size must be at least 16x16, got {width}x{height}")
    sensor = Sensor.for_view(robot.name, CAMERA_ALIASES.get(camera, camera), size)
    model, camera = sensor.model, sensor.camera_name
    sites, hidden = sensor.points.sites, sensor.points.hidden_groups
    if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
        raise ValueError(
            f"image size {width}x{height} exceeds the model's offscreen buffer "
            f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}"
        )
    data = mujoco.MjData(model)
    if q is None and sensor.view == EYE_IN_HAND:
        bounds = (robot.q_min, robot.q_max)
        q = sample_viewed_configuration(sensor, data, np.random.default_rng(seed), bounds, 40)
    elif q is None:
        q = np.radians(DISPLAY_POSES_DEG[robot.name])
    q = check_q(robot, q)
    outside = (q < robot.q_min) | (q > robot.q_max)
    if np.any(outside):
        raise ValueError(f"joints {np.flatnonzero(outside) + 1} are outside their limits")
    data.qpos[: robot.n_joints] = q
    mujoco.mj_forward(model, data)

    with open_renderer(model, width, height) as renderer:
        set_render_quality(model, video=False)
        detection = detect_markers(render_frame(renderer, data, camera, hidden))
        set_render_quality(model, video=True)
        picture = render_frame(renderer, data, camera, hidden)
    sensor.fix_camera(data)
    projected, depths = sensor.project_data(data)
    visible = sensor.in_image(projected, depths)

    canvas = np.ascontiguousarray(picture[..., ::-1])
    errors = np.linalg.norm(detection.centroids - projected, axis=1)
    for i, marker in enumerate(MARKERS):
        bgr = marker.draw_rgb[::-1]
        if visible[i]:
            centre = tuple(int(round(v * 16)) for v in projected[i] - 0.5)
            cv2.circle(canvas, centre, 12 * 16, bgr, 1, cv2.LINE_AA, shift=4)
            cv2.putText(
                canvas,
                sites[i],
                (int(projected[i, 0]) + 14, int(projected[i, 1]) - 8),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.4,
                bgr,
                1,
                cv2.LINE_AA,
            )
        if detection.visible[i]:
            tip = tuple(int(round(v)) for v in detection.centroids[i] - 0.5)
            cv2.drawMarker(canvas, tip, (255, 255, 255), cv2.MARKER_CROSS, 8, 1)
    angles = ", ".join(f"{v:.0f}" for v in np.degrees(q))
    label = f"{robot.title} / {sensor.view.name} / q(deg) = {angles}"
    cv2.putText(
        canvas, label, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA
    )
    cv2.putText(
        canvas,
        "circle: projected by the camera model, cross: detected centroid",
        (8, height - 10),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.4,
        (255, 255, 255),
        1,
        cv2.LINE_AA,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.stem}.partial.png")
    if not cv2.imwrite(str(partial), canvas):
        raise OSError(f"could not write {partial}")
    os.replace(partial, out)

    found = [
        f"{name}: {err:.3f} px" if ok else f"{name}: not detected"
        for name, err, ok in zip(sites, errors, detection.visible, strict=True)
    ]
    return f"wrote {out} ({width}x{height})\nprojected vs detected: " + ", ".join(found)
