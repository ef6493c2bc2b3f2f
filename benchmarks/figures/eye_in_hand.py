"""Figures 2.7 and 2.8: the graph of the 2-DOF eye-in-hand PKM, the wrist camera's image
of one landmark about 10 m along y0, with J1 and J2 over a quarter revolution: hyperbolic
cross-sections, an open surface, and a crease."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import to_rgba

from ..analysis.plotting import save_figure
from .common import (
    EYE_IN_HAND_ENV,
    TWO_DOF_EYE_IN_HAND,
    FigureCheck,
    Sampling,
    make_env,
)
from .conics import ConicFit, fit_conic, line_width_px
from .graph import plot_pkm_graph
from .maps import (
    GridSample,
    PointMap,
    crease_offset,
    joint_pose,
    roots_on_grid,
)

SURFACE_FILE = "fig_2_7_2_8.png"
SECTIONS_FILE = "fig_2_7_2_8_sections.png"
TURN_SAMPLES = 361  # J2 samples of one full turn, for the depth of the landmark
INSIDE, OUTSIDE = "#5b8fc9", "#c9c9c9"  # colours of poses that see the landmark or not


@dataclass(frozen=True)
class EyeInHandPKM:
    """The sampled graph: J1, J2 (rad, the env's quarter revolutions), the landmark's
    image, one conic fit per J1, its depth (m) over a full J2 turn per J1, the crease
    J1 values (rad) and the width (px) of each crease's image over the J2 range."""

    j1: np.ndarray
    j2: np.ndarray
    sample: GridSample
    inside: np.ndarray  # (n1, n2) bool: in front of the camera and within the image
    fits: list[ConicFit]
    turn_j2: np.ndarray
    turn_depths: np.ndarray  # (n1, TURN_SAMPLES), m
    crease_j1: list[float]
    crease_width_px: list[float]


def _depths_over_turn(point_map: PointMap, env: gym.Env, j1: np.ndarray, j2: np.ndarray):
    return np.array([[point_map.view(joint_pose(env, a, b)).depths[0] for b in j2] for a in j1])


def _crease_width(point_map: PointMap, env: gym.Env, j1: float, j2: np.ndarray) -> float:
    return line_width_px(np.array([point_map.view(joint_pose(env, j1, b)).pixels[0] for b in j2]))


def sample_eye_in_hand_pkm(env: gym.Env, sampling: Sampling) -> EyeInHandPKM:
    """The 2-DOF eye-in-hand PKM of ``env`` over its J1 and J2 ranges."""
    base = env.unwrapped
    point_map = PointMap(env)
    j1 = np.linspace(base.q_low[0], base.q_high[0], sampling.eye_in_hand_samples)
    j2 = np.linspace(base.q_low[1], base.q_high[1], sampling.eye_in_hand_samples)
    sample = point_map.grid(j1, j2)
    width, height = base.image_size
    x, y = sample.pixels[..., 0], sample.pixels[..., 1]
    inside = (sample.depths > 0) & (x >= 0) & (x <= width) & (y >= 0) & (y <= height)
    turn_j2 = np.linspace(-np.pi, np.pi, TURN_SAMPLES)
    crease_j1 = roots_on_grid(lambda a: crease_offset(point_map.view(joint_pose(env, a, 0.0))), j1)
    return EyeInHandPKM(
        j1,
        j2,
        sample,
        inside,
        [fit_conic(row) for row in sample.pixels],
        turn_j2,
        _depths_over_turn(point_map, env, j1, turn_j2),
        crease_j1,
        [_crease_width(point_map, env, a, j2) for a in crease_j1],
    )


def _plot_surface(pkm: EyeInHandPKM, path: Path) -> None:
    plot_pkm_graph(
        pkm.sample,
        pkm.j1,
        np.where(pkm.inside[..., None], to_rgba(INSIDE), to_rgba(OUTSIDE)),
        ((28, -58), (12, 30)),
        7,
        "Graph of the 2-DOF eye-in-hand PKM (far landmark), J1 and J2 over a quarter "
        "revolution; blue: landmark inside the image, gray: outside",
        path,
    )


def _plot_sections(pkm: EyeInHandPKM, width: int, height: int, path: Path) -> None:
    figure, (image, depth) = plt.subplots(1, 2, figsize=(12, 5))
    colour_map = plt.get_cmap("viridis")
    extent = np.abs(pkm.sample.pixels - [width / 2, height / 2]).max() * 1.3
    xs = np.linspace(width / 2 - extent, width / 2 + extent, 400)
    ys = np.linspace(height / 2 - extent, height / 2 + extent, 400)
    grid_x, grid_y = np.meshgrid(xs, ys)
    step = max(1, len(pkm.j1) // 4)
    for index in range(0, len(pkm.j1), step):
        colour = colour_map(index / (len(pkm.j1) - 1))
        curve = pkm.sample.pixels[index]
        image.contour(xs, ys, pkm.fits[index].values(grid_x, grid_y), [0.0], colors=[colour])
        label = f"J1 = {np.degrees(pkm.j1[index]):.0f} deg"
        image.plot(curve[:, 0], curve[:, 1], color=colour, lw=3.5, label=label)
    image.add_patch(plt.Rectangle((0, 0), width, height, fill=False, ls="--", color="gray"))
    image.set(xlim=(xs[0], xs[-1]), ylim=(ys[-1], ys[0]), aspect="equal")
    image.set_xlabel("image x (px)")
    image.set_ylabel("image y (px)")
    image.set_title(
        "cross-sections (fixed J1; thick: the J2 quarter revolution)\nand their fitted "
        "conics (thin): hyperbolas; dashed: the image",
        fontsize=9,
    )
    image.legend(fontsize=7, loc="lower right")
    for index in range(0, len(pkm.j1), step):
        colour = colour_map(index / (len(pkm.j1) - 1))
        label = f"J1 = {np.degrees(pkm.j1[index]):.0f} deg"
        depth.plot(np.degrees(pkm.turn_j2), pkm.turn_depths[index], color=colour, label=label)
    depth.axhline(0.0, color="k", lw=0.8)
    depth.axvspan(*np.degrees(pkm.j2[[0, -1]]), color="C1", alpha=0.15, label="J2 range")
    depth.set_xlabel("J2 over a full turn (deg)")
    depth.set_ylabel("landmark depth Z in the camera frame (m)")
    depth.set_title("Z = 0: the landmark in the camera's x-y plane, image at infinity", fontsize=9)
    depth.grid(alpha=0.3)
    depth.legend(fontsize=7)
    figure.tight_layout()
    save_figure(figure, path)


def _hyperbola_check(pkm: EyeInHandPKM) -> FigureCheck:
    discriminants = np.array([fit.normalised_discriminant for fit in pkm.fits])
    residual = max(fit.max_residual_px for fit in pkm.fits)
    hyperbolas = int(np.sum(discriminants > 0))
    return FigureCheck(
        "Figures 2.7 and 2.8",
        SECTIONS_FILE,
        'Section 2.2.3, eye-in-hand: "the cross sections of the surface are hyperbolas".',
        f"{hyperbolas} of {len(pkm.fits)} J1 cross-sections fit hyperbolas: normalised "
        f"discriminant from {discriminants.min():.2e} to {discriminants.max():.3f} (> 0), "
        f"largest Sampson residual {residual:.1e} px",
        hyperbolas == len(pkm.fits) and residual < 1e-6,
        {
            "hyperbola_fraction": hyperbolas / len(pkm.fits),
            "min_discriminant": float(discriminants.min()),
            "max_residual_px": residual,
        },
    )


def _open_check(pkm: EyeInHandPKM) -> FigureCheck:
    crossings = np.sum(np.diff(np.sign(pkm.turn_depths), axis=1) != 0, axis=1)
    unbounded = float(np.mean(crossings >= 2))
    nearest = float(pkm.sample.depths.min())
    return FigureCheck(
        "Figures 2.7 and 2.8",
        SECTIONS_FILE,
        "Section 2.2.3: the surface is not closed, because the landmark's image lies at "
        "infinity when the landmark is in the x-y plane of the camera frame.",
        f"over a full J2 turn the landmark's depth crosses Z = 0 at "
        f"{100 * unbounded:.0f} % of the sampled J1, so each cross-section runs off to "
        f"infinity; within the quarter revolution Z stays >= {nearest:.2f} m",
        unbounded == 1.0 and nearest > 0,
        {"unbounded_fraction": unbounded, "min_depth_m": nearest},
    )


def _in_view_check(pkm: EyeInHandPKM, width: int, height: int) -> FigureCheck:
    fraction = float(pkm.inside.mean())
    x, y = pkm.sample.pixels[..., 0], pkm.sample.pixels[..., 1]
    return FigureCheck(
        "Figures 2.7 and 2.8",
        SURFACE_FILE,
        'Section 2.2.3: "To insure that this point remained within the field of view at all '
        'times, J1 and J2 were allowed to rotate only a quarter of a revolution."',
        f"the landmark is inside the {width}x{height} image at {100 * fraction:.1f} % of the "
        f"quarter-revolution grid (x from {x.min():.0f} to {x.max():.0f} px, y from "
        f"{y.min():.0f} to {y.max():.0f} px)",
        fraction == 1.0,
        {"inside_fraction": fraction},
    )


def _crease_check(pkm: EyeInHandPKM) -> FigureCheck:
    creases = ", ".join(
        f"J1 = {np.degrees(a):.2f} deg (width {w:.1e} px)"
        for a, w in zip(pkm.crease_j1, pkm.crease_width_px, strict=True)
    )
    width = max(pkm.crease_width_px, default=np.inf)
    return FigureCheck(
        "Figures 2.7 and 2.8",
        SURFACE_FILE,
        'Section 2.2.3, eye-in-hand: "here too the surface exhibits crease-like features".',
        f"{len(pkm.crease_j1)} crease(s) in the J1 range, where J2 turns the camera centre in "
        f"the plane of the landmark's circle and its image is a line segment: {creases}",
        bool(pkm.crease_j1) and width < 1e-6,
        {"crease_count": float(len(pkm.crease_j1)), "max_width_px": width},
    )


def figures_2_7_2_8(out_dir: Path, sampling: Sampling) -> list[FigureCheck]:
    """Sample the 2-DOF eye-in-hand PKM, draw its graph and cross-sections, check them."""
    with make_env(EYE_IN_HAND_ENV, **TWO_DOF_EYE_IN_HAND) as env:
        pkm = sample_eye_in_hand_pkm(env, sampling)
        width, height = env.unwrapped.image_size
    _plot_surface(pkm, out_dir / SURFACE_FILE)
    _plot_sections(pkm, width, height, out_dir / SECTIONS_FILE)
    return [
        _in_view_check(pkm, width, height),
        _hyperbola_check(pkm),
        _open_check(pkm),
        _crease_check(pkm),
    ]
