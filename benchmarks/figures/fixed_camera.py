"""Figures 2.5 and 2.6: the graph of the 2-DOF fixed-camera PKM, the image point of the
frame-6 origin over (J1, J2), with its elliptic cross-sections, the hand's sphere and the
crease where det J changes sign."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap, to_rgba

from ..analysis.plotting import save_figure
from .common import (
    FIXED_CAMERA_ENV,
    TWO_DOF_FIXED_CAMERA,
    FigureCheck,
    Sampling,
    make_env,
)
from .conics import ConicFit, fit_conic, line_width_px
from .graph import plot_pkm_graph
from .maps import (
    GridSample,
    PointMap,
    View,
    crease_offset,
    jacobian_determinants,
    joint_pose,
    roots_on_grid,
)

SURFACE_FILE = "fig_2_5_2_6.png"
SECTIONS_FILE = "fig_2_5_2_6_sections.png"
CREASE_SAMPLES = 721  # J2 samples of one full turn on a crease slice
SIGN_STEP = 0.01  # rad either side of a crease endpoint at which det J is read
POSITIVE, NEGATIVE = "#e6a157", "#5b8fc9"  # colours of det J > 0 and det J < 0


@dataclass(frozen=True)
class Crease:
    """A degenerate cross-section: J1 (rad), the segment's width (px), and per endpoint
    (where dp/dJ2 vanishes in the image) its J2 (rad) and det J (px^2/rad^2) a step
    before and after it in J2 and in J1."""

    j1: float
    pixels: np.ndarray  # (CREASE_SAMPLES, 2), px: the image of one full J2 turn
    width_px: float
    endpoints_j2: list[float]
    det_across_j2: list[tuple[float, float]]
    det_across_j1: list[tuple[float, float]]


@dataclass(frozen=True)
class FixedCameraPKM:
    """The sampled graph: J1, J2 (rad; J2 one full turn, endpoint repeated), the image
    point, det J, one conic fit per J1, the creases and the kinematic singular J2."""

    j1: np.ndarray
    j2: np.ndarray
    sample: GridSample
    det: np.ndarray
    fits: list[ConicFit]
    creases: list[Crease]
    kinematic_j2: list[float]


def _along_segment(env: gym.Env, j1: float, direction: np.ndarray) -> Callable[[float], float]:
    """dp/dJ2 (px/rad) along the crease segment's direction, as a function of J2."""
    return lambda j2: float(
        env.unwrapped.feature_jacobian(joint_pose(env, j1, j2))[:, 1] @ direction
    )


def _det(env: gym.Env, j1: float, j2: float) -> float:
    return float(np.linalg.det(env.unwrapped.feature_jacobian(joint_pose(env, j1, j2))))


def _crease(env: gym.Env, point_map: PointMap, j1: float) -> Crease:
    j2 = np.linspace(-np.pi, np.pi, CREASE_SAMPLES)
    pixels = np.array([point_map.view(joint_pose(env, j1, b)).pixels[0] for b in j2])
    direction = np.linalg.svd(pixels - pixels.mean(axis=0))[2][0]
    ends = roots_on_grid(_along_segment(env, j1, direction), j2[:-1])
    return Crease(
        j1,
        pixels,
        line_width_px(pixels),
        ends,
        [(_det(env, j1, e - SIGN_STEP), _det(env, j1, e + SIGN_STEP)) for e in ends],
        [(_det(env, j1 - SIGN_STEP, e), _det(env, j1 + SIGN_STEP, e)) for e in ends],
    )


def _radial_offset(view: View, shoulder: np.ndarray) -> float:
    """(p - O0) . (a2 x a1) (m), with a1, a2 the axes of J1, J2 (world) and O0 the
    shoulder, where they meet: zero where the hand point lies in the plane of the two axes,
    where dp/dJ1 and dp/dJ2 are parallel (the arm's own singularity)."""
    return float(
        (view.points_world[0] - shoulder) @ np.cross(view.joint_axes[1], view.joint_axes[0])
    )


def sample_fixed_camera_pkm(env: gym.Env, sampling: Sampling) -> FixedCameraPKM:
    """The 2-DOF fixed-camera PKM of ``env`` over J1 in its joint range and J2 over a full
    turn, as the report draws it (beyond J2's joint range: only geometry is used here)."""
    base = env.unwrapped
    point_map = PointMap(env)
    j1 = np.linspace(base.q_low[0], base.q_high[0], sampling.fixed_j1_samples)
    j2 = np.linspace(-np.pi, np.pi, sampling.fixed_j2_samples)
    sample = point_map.grid(j1, j2)
    crease_j1 = roots_on_grid(lambda a: crease_offset(point_map.view(joint_pose(env, a, 0.0))), j1)
    shoulder = base.robot.base_in_world[:3, 3]
    kinematic_j2 = roots_on_grid(
        lambda b: _radial_offset(point_map.view(joint_pose(env, 0.0, b)), shoulder), j2[:-1]
    )
    return FixedCameraPKM(
        j1,
        j2,
        sample,
        jacobian_determinants(env, j1, j2),
        [fit_conic(row[:-1]) for row in sample.pixels],
        [_crease(env, point_map, a) for a in crease_j1],
        kinematic_j2,
    )


def _plot_surface(pkm: FixedCameraPKM, path: Path) -> None:
    def creases(axis: plt.Axes) -> None:
        for crease in pkm.creases:
            axis.plot(*crease.pixels.T, np.degrees(crease.j1), "k-", lw=2.5, zorder=5)

    plot_pkm_graph(
        pkm.sample,
        pkm.j1,
        np.where(pkm.det[..., None] > 0, to_rgba(POSITIVE), to_rgba(NEGATIVE)),
        ((28, -58), (8, 28)),
        5,
        "Graph of the 2-DOF fixed-camera PKM (frame-6 origin), J2 over a full turn; "
        "orange det J > 0, blue det J < 0, black: the creases",
        path,
        creases,
    )


def _plot_sections(pkm: FixedCameraPKM, width: int, height: int, path: Path) -> None:
    figure, (image, joints) = plt.subplots(1, 2, figsize=(12, 5))
    colour_map = plt.get_cmap("viridis")
    step = max(1, len(pkm.j1) // 8)
    for index in range(0, len(pkm.j1), step):
        fraction = index / (len(pkm.j1) - 1)
        curve = pkm.sample.pixels[index]
        label = f"J1 = {np.degrees(pkm.j1[index]):.0f} deg"
        image.plot(curve[:, 0], curve[:, 1], color=colour_map(fraction), lw=1, label=label)
    for crease in pkm.creases:
        image.plot(*crease.pixels.T, "k-", lw=2.5)
    image.plot([], [], "k-", lw=2.5, label="crease (segment)")
    image.add_patch(plt.Rectangle((0, 0), width, height, fill=False, ls="--", color="gray"))
    image.set(xlim=(-20, width + 20), ylim=(height + 20, -20), aspect="equal")
    image.set_xlabel("image x (px)")
    image.set_ylabel("image y (px)")
    image.set_title("cross-sections (fixed J1, full J2 turn): ellipses", fontsize=10)
    image.legend(fontsize=7, loc="lower right")
    j2_deg, j1_deg = np.degrees(pkm.j2), np.degrees(pkm.j1)
    joints.pcolormesh(
        j2_deg,
        j1_deg,
        np.sign(pkm.det),
        cmap=ListedColormap([NEGATIVE, POSITIVE]),
        shading="nearest",
    )
    joints.contour(j2_deg, j1_deg, pkm.det, [0.0], colors="k", linewidths=1)
    for crease in pkm.creases:
        joints.axhline(np.degrees(crease.j1), color="k", ls="--", lw=0.8)
        joints.plot(
            np.degrees(crease.endpoints_j2),
            [np.degrees(crease.j1)] * len(crease.endpoints_j2),
            "ro",
            ms=5,
        )
    for j2 in pkm.kinematic_j2:
        joints.axvline(np.degrees(j2), color="w", ls=":", lw=1.2)
    joints.set_xlabel("J2 (deg)")
    joints.set_ylabel("J1 (deg)")
    joints.set_title(
        "sign of det J (orange +, blue -), det J = 0 (black);\ncreases (dashed) and their "
        "segment ends (red), arm singularity (white dotted)",
        fontsize=9,
    )
    figure.tight_layout()
    save_figure(figure, path)


def _sphere_check(pkm: FixedCameraPKM, shoulder: np.ndarray) -> FigureCheck:
    radius = np.linalg.norm(pkm.sample.points_world - shoulder, axis=-1)
    spread = float(np.ptp(radius))
    return FigureCheck(
        "Figures 2.5 and 2.6",
        SURFACE_FILE,
        "Section 2.2.3: with J3..J6 held, the reachable positions of the hand lie on the "
        "surface of an ellipsoid whose axes are the axes of rotation of J1 and J2.",
        f"distance of the frame-6 origin from the shoulder (where the J1 and J2 axes meet) "
        f"over the {radius.size}-pose grid: {radius.mean():.6f} m, spread {spread:.1e} m: "
        "a sphere, the ellipsoid with equal axes",
        spread < 1e-9,
        {"radius_m": float(radius.mean()), "radius_spread_m": spread},
    )


def _ellipse_check(pkm: FixedCameraPKM) -> FigureCheck:
    discriminants = np.array([fit.normalised_discriminant for fit in pkm.fits])
    residual = max(fit.max_residual_px for fit in pkm.fits)
    flattest = int(np.argmax(discriminants))
    to_crease = min((abs(pkm.j1[flattest] - c.j1) for c in pkm.creases), default=np.inf)
    ellipses = int(np.sum(discriminants < 0))
    return FigureCheck(
        "Figures 2.5 and 2.6",
        SECTIONS_FILE,
        'Section 2.2.3: "For each fixed setting of J1, the curve traced in the image by the '
        'point p through one full rotation of J2 is an ellipse."',
        f"{ellipses} of {len(pkm.fits)} J1 cross-sections fit ellipses: normalised "
        f"discriminant (b^2 - 4ac)/(2a^2 + b^2 + 2c^2) from {discriminants.min():.3f} to "
        f"{discriminants.max():.4f} (flattest at J1 = {np.degrees(pkm.j1[flattest]):.1f} deg, "
        f"{np.degrees(to_crease):.1f} deg from a crease), largest Sampson residual "
        f"{residual:.1e} px",
        ellipses == len(pkm.fits) and residual < 1e-6,
        {
            "ellipse_fraction": ellipses / len(pkm.fits),
            "max_discriminant": float(discriminants.max()),
            "max_residual_px": residual,
        },
    )


def _sign_changes(crease: Crease) -> int:
    """Endpoints of ``crease`` across which det J changes sign both in J2 and in J1."""
    pairs = zip(crease.det_across_j2, crease.det_across_j1, strict=True)
    return sum(a[0] * a[1] < 0 and b[0] * b[1] < 0 for a, b in pairs)


def _crease_text(crease: Crease) -> str:
    ends = ", ".join(
        f"J2 = {np.degrees(e):.1f} deg (det J {a[0]:+.1f} -> {a[1]:+.1f} in J2, "
        f"{b[0]:+.1f} -> {b[1]:+.1f} in J1)"
        for e, a, b in zip(
            crease.endpoints_j2, crease.det_across_j2, crease.det_across_j1, strict=True
        )
    )
    return f"J1 = {np.degrees(crease.j1):.2f} deg, width {crease.width_px:.1e} px, ends at {ends}"


def _crease_check(pkm: FixedCameraPKM) -> FigureCheck:
    ends = sum(len(crease.endpoints_j2) for crease in pkm.creases)
    changes = sum(_sign_changes(crease) for crease in pkm.creases)
    width = max((crease.width_px for crease in pkm.creases), default=np.inf)
    arm = ", ".join(f"{np.degrees(j2):.2f}" for j2 in pkm.kinematic_j2)
    return FigureCheck(
        "Figures 2.5 and 2.6",
        SECTIONS_FILE,
        'Section 2.2.3: "the surface exhibits a crease-like singularity": for one setting of '
        "J1 the point p turns in a plane through the camera and traces a line segment; "
        "section 2.2.2: crossing a singularity shows as a change in the sign of det J.",
        f"{len(pkm.creases)} creases in the J1 range (step {SIGN_STEP} rad either side): "
        + "; ".join(_crease_text(crease) for crease in pkm.creases)
        + f". det J changes sign at {changes} of {ends} segment ends. det J also vanishes "
        f"for every J1 at J2 = {arm} deg, where the hand point lies in the plane of the J1 "
        "and J2 axes: a singularity of the arm, not of the view",
        bool(pkm.creases) and width < 1e-6 and changes == ends > 0,
        {
            "crease_count": float(len(pkm.creases)),
            "max_width_px": width,
            "endpoint_count": float(ends),
            "sign_change_count": float(changes),
        },
    )


def figures_2_5_2_6(out_dir: Path, sampling: Sampling) -> list[FigureCheck]:
    """Sample the 2-DOF fixed-camera PKM, draw its graph and cross-sections, check them."""
    with make_env(FIXED_CAMERA_ENV, **TWO_DOF_FIXED_CAMERA) as env:
        pkm = sample_fixed_camera_pkm(env, sampling)
        width, height = env.unwrapped.image_size
        shoulder = env.unwrapped.robot.base_in_world[:3, 3]
    _plot_surface(pkm, out_dir / SURFACE_FILE)
    _plot_sections(pkm, width, height, out_dir / SECTIONS_FILE)
    return [_sphere_check(pkm, shoulder), _ellipse_check(pkm), _crease_check(pkm)]
