"""Table 2.1 (the 2-DOF PUMA's DH parameters, hand positions from the DH chain against
MuJoCo) and Figure 2.3 (image x of a hand point against the wrist joint J5 for several
shoulder settings J2, fixed camera)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pkm_gym.kinematics import forward_kinematics
from pkm_gym.robots.puma560 import PUMA560
from pkm_gym.tasks import TABLE_2_1_HELD

from ..analysis.plotting import save_figure
from .common import (
    FIXED_CAMERA_ENV,
    TWO_DOF_FIXED_CAMERA,
    FigureCheck,
    Sampling,
    make_env,
)
from .maps import PointMap, joint_pose

# The report's Table 2.1 (Cucka and Ohya 1994, section 2.2.2), one row per joint:
# l_i (mm), alpha_i (rad), d_i (mm), beta_i (rad; None where beta_i is q_1 or q_2).
REPORT_TABLE_2_1 = (
    (0.0, -np.pi / 2, 0.0, None),
    (431.8, 0.0, 149.09, None),
    (-20.32, np.pi / 2, 0.0, np.pi / 2),
    (0.0, -np.pi / 2, 433.07, 0.0),
    (0.0, np.pi / 2, 0.0, 0.0),
    (0.0, 0.0, 56.25, 0.0),
)
TABLE_POSES = 6  # (J1, J2) poses of the hand-position table: zero, then seeded draws
TABLE_SEED = 0
# Figure 2.3: shoulder settings (deg about Table 2.1's J2 = 0), the first hand marker,
# and the relative slope spread below which "the slopes vary little" counts as holding.
SHOULDER_SETTINGS_DEG = (-20.0, -10.0, 0.0, 10.0, 20.0)
SLOPE_SPREAD_LIMIT = 0.25


def _table_parameter_errors() -> tuple[float, float]:
    """Largest differences between our PUMA 560 table (with J3..J6 at
    ``TABLE_2_1_HELD``) and the report's: lengths in mm, angles in rad."""
    length, angle = 0.0, 0.0
    for link, held, (l_mm, alpha, d_mm, beta) in zip(
        PUMA560.links, TABLE_2_1_HELD, REPORT_TABLE_2_1, strict=True
    ):
        length = max(length, abs(link.a * 1e3 - l_mm), abs(link.d * 1e3 - d_mm))
        angle = max(angle, abs(link.alpha - alpha), 0.0 if beta is None else abs(held - beta))
    return length, angle


def _table_poses() -> np.ndarray:
    """(J1, J2) poses (rad): the zero pose, then seeded draws within the joint ranges."""
    rng = np.random.default_rng(TABLE_SEED)
    draws = rng.uniform(PUMA560.q_min[:2], PUMA560.q_max[:2], (TABLE_POSES - 1, 2))
    return np.vstack([np.zeros(2), draws])


def _position_table(dh: np.ndarray, sim: np.ndarray, poses: np.ndarray) -> str:
    """Markdown table of hand positions (world, m) from the DH chain and from MuJoCo."""
    lines = [
        "| J1 (deg) | J2 (deg) | DH x, y, z (m) | MuJoCo x, y, z (m) | difference (m) |",
        "|---:|---:|---|---|---:|",
    ]
    for pose, a, b in zip(poses, dh, sim, strict=True):
        j1, j2 = np.degrees(pose)
        dh_text = ", ".join(f"{v:.6f}" for v in a)
        sim_text = ", ".join(f"{v:.6f}" for v in b)
        lines.append(
            f"| {j1:.1f} | {j2:.1f} | {dh_text} | {sim_text} | {np.linalg.norm(a - b):.1e} |"
        )
    return "\n".join(lines)


def table_2_1() -> list[FigureCheck]:
    """Our DH table against the report's, and the hand position (origin of frame 6, the
    site ``ee``) of the 2-DOF arm from ``base_in_world @ A_{0,6}`` against MuJoCo."""
    length_mm, angle_rad = _table_parameter_errors()
    with make_env(FIXED_CAMERA_ENV, **TWO_DOF_FIXED_CAMERA) as env:
        point_map = PointMap(env)
        poses = _table_poses()
        full = [joint_pose(env, *pose) for pose in poses]
        sim = np.array([point_map.view(q).points_world[0] for q in full])
    dh = np.array(
        [(PUMA560.base_in_world @ forward_kinematics(PUMA560, q)[-1])[:3, 3] for q in full]
    )
    difference = float(np.max(np.linalg.norm(dh - sim, axis=1)))
    return [
        FigureCheck(
            "Table 2.1",
            None,
            "Table 2.1 (section 2.2.2): the PUMA's l, alpha, d for J1..J6 and beta = pi/2, "
            "0, 0, 0 for the held joints J3..J6 (Fu, Gonzalez and Lee's table).",
            f"largest difference of our table: {length_mm:.1e} mm in l and d, "
            f"{angle_rad:.1e} rad in alpha and beta",
            length_mm < 1e-9 and angle_rad < 1e-12,
            {"length_error_mm": length_mm, "angle_error_rad": angle_rad},
        ),
        FigureCheck(
            "Table 2.1",
            None,
            "Section 2.1.1: the hand's position follows from the DH chain, "
            "M_0 = A_{0,1} A_{1,2} ... A_{n-1,n} M_n; here the MuJoCo model must agree.",
            f"largest |DH - MuJoCo| over {len(poses)} poses of the 2-DOF arm: {difference:.1e} m",
            difference < 1e-9,
            {"max_difference_m": difference},
            _position_table(dh, sim, poses),
        ),
    ]


def _wrist_pose(j2: float, j5: float) -> np.ndarray:
    """Six joint angles (rad): Table 2.1's values with J2 and J5 set."""
    q = np.array(TABLE_2_1_HELD)
    q[1], q[4] = j2, j5
    return q


def _wrist_curves(sampling: Sampling) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J5 samples (rad), image x (px) and exact dx/dJ5 (px/rad) of the first hand marker,
    one row per shoulder setting; other joints at Table 2.1's values."""
    with make_env(FIXED_CAMERA_ENV, n_joints=6) as env:
        point_map = PointMap(env)
        base = env.unwrapped
        j5 = np.linspace(base.q_low[4], base.q_high[4], sampling.wrist_samples)
        x, slope = [], []
        for j2 in np.radians(SHOULDER_SETTINGS_DEG):
            poses = [_wrist_pose(j2, w) for w in j5]
            x.append([point_map.view(q).pixels[0, 0] for q in poses])
            slope.append([base.feature_jacobian(q)[0, 4] for q in poses])
    return j5, np.array(x), np.array(slope)


def _plot_wrist_curves(j5: np.ndarray, x: np.ndarray, slope: np.ndarray, path: Path) -> None:
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for index, j2 in enumerate(SHOULDER_SETTINGS_DEG):
        label = f"J2 = {j2:+.0f} deg"
        left.plot(np.degrees(j5), x[index], color=f"C{index}", label=label)
        right.plot(np.degrees(j5), slope[index], color=f"C{index}", label=label)
    left.set_ylabel("image x of hand marker 0 (px)")
    right.set_ylabel("slope dx/dJ5 (px/rad)")
    for axis in (left, right):
        axis.set_xlabel("wrist rotation J5 (deg)")
        axis.grid(alpha=0.3)
    left.legend(fontsize=8)
    figure.suptitle("Figure 2.3: image x vs wrist J5 for five shoulder settings, fixed camera")
    figure.tight_layout()
    save_figure(figure, path)


def figure_2_3(out_dir: Path, sampling: Sampling) -> list[FigureCheck]:
    """x of the first hand marker vs J5 for five J2 settings 10 deg apart; the spread of
    the slopes across the curves at each J5, relative to the RMS slope."""
    j5, x, slope = _wrist_curves(sampling)
    rms = float(np.sqrt(np.mean(slope**2)))
    spread = float(np.median(slope.std(axis=0)) / rms)
    adjacent = float(np.median(np.abs(np.diff(slope, axis=0)).mean(axis=0)) / rms)
    _plot_wrist_curves(j5, x, slope, out_dir / "fig_2_3.png")
    return [
        FigureCheck(
            "Figure 2.3",
            "fig_2_3.png",
            "Section 2.2.2: for the image x of a hand point against wrist rotation J5 at "
            'several shoulder settings J2, "the slopes vary little from curve to curve". '
            f"Counted as holding when the relative spread is below {SLOPE_SPREAD_LIMIT}.",
            f"relative spread of dx/dJ5 across the curves (median over J5 of the standard "
            f"deviation over J2 = {SHOULDER_SETTINGS_DEG[0]:+.0f}..{SHOULDER_SETTINGS_DEG[-1]:+.0f}"
            f" deg, over the RMS slope {rms:.1f} px/rad): {spread:.3f}; adjacent curves "
            f"(10 deg apart) differ by {adjacent:.3f} of the RMS slope",
            spread < SLOPE_SPREAD_LIMIT,
            {"relative_spread": spread, "adjacent_spread": adjacent, "rms_slope_px_per_rad": rms},
        )
    ]
