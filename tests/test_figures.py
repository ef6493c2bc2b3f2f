"""The report's figures regenerated on a reduced sampling: the numbers behind each claim,
the conic fits they rest on, and the files and document they write."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from pkm_gym.benchmarks.figures.conics import fit_conic, line_width_px
from pkm_gym.benchmarks.figures.reproduce import FigureCheck, make_figures
from pkm_gym.benchmarks.figures.sequences import crop_box


@pytest.fixture(scope="module")
def figures(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[FigureCheck]]:
    out_dir = tmp_path_factory.mktemp("figures")
    return out_dir, make_figures(out_dir, quick=True)


def _values(checks: list[FigureCheck], figure: str, key: str, index: int = 0) -> dict:
    """The values of the ``index``-th check of ``figure`` that measures ``key``."""
    matches = [c.values for c in checks if c.figure == figure and key in c.values]
    return matches[index]


# ----- the conic fits -------------------------------------------------------------------
def test_conic_fit_tells_circle_ellipse_hyperbola() -> None:
    t = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
    circle = fit_conic(np.column_stack([300 + 50 * np.cos(t), 200 + 50 * np.sin(t)]))
    assert circle.normalised_discriminant == pytest.approx(-1.0, abs=1e-9)
    # Axes 80 and 20 px: -2 A^2 B^2 / (A^4 + B^4) with A, B the semi-axes.
    ellipse = fit_conic(
        np.column_stack([80 * np.cos(t), 20 * np.sin(t)]) @ [[0.6, 0.8], [-0.8, 0.6]]
    )
    assert ellipse.normalised_discriminant == pytest.approx(-2 * 80**2 * 20**2 / (80**4 + 20**4))
    assert ellipse.max_residual_px < 1e-9
    s = np.linspace(-1.5, 1.5, 30)
    hyperbola = fit_conic(np.column_stack([100 * np.cosh(s), 40 * np.sinh(s)]))
    assert hyperbola.normalised_discriminant > 0
    assert hyperbola.values(np.array([100.0]), np.array([0.0]))[0] == pytest.approx(0, abs=1e-9)


def test_conic_fit_residual_sees_points_off_a_conic() -> None:
    t = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
    wobbly = np.column_stack([(60 + 5 * np.cos(5 * t)) * np.cos(t), 60 * np.sin(t)])
    assert fit_conic(wobbly).max_residual_px > 1.0
    with pytest.raises(ValueError, match="at least 6"):
        fit_conic(wobbly[:5])


def test_line_width_is_zero_on_a_segment_only() -> None:
    t = np.linspace(0.0, 1.0, 20)
    assert line_width_px(np.column_stack([10 + 30 * t, 5 - 20 * t])) < 1e-12
    assert line_width_px(np.column_stack([t, t**2]) * 100) > 1.0


def test_crop_box_keeps_the_aspect_ratio_inside_the_image() -> None:
    rows, columns = crop_box(np.array([[20.0, 30.0], [100.0, 90.0]]), 640, 480)
    assert (rows.start, columns.start) == (0, 0)
    assert (columns.stop - columns.start) * 480 == pytest.approx(
        (rows.stop - rows.start) * 640, abs=640
    )
    rows, columns = crop_box(np.array([[-50.0, -50.0], [700.0, 500.0]]), 640, 480)
    assert (rows, columns) == (slice(0, 480), slice(0, 640))


# ----- the report's claims -----------------------------------------------------------------
def test_table_2_1_and_mujoco_agree_with_the_dh_chain(figures) -> None:
    _, checks = figures
    table = _values(checks, "Table 2.1", "length_error_mm")
    assert table["length_error_mm"] < 1e-9 and table["angle_error_rad"] < 1e-12
    assert _values(checks, "Table 2.1", "max_difference_m")["max_difference_m"] < 1e-9


def test_figure_2_3_slope_spread_is_measured(figures) -> None:
    _, checks = figures
    values = _values(checks, "Figure 2.3", "relative_spread")
    # About 0.26 on our model (see docs): a broken camera or kinematics moves it.
    assert 0.2 < values["relative_spread"] < 0.35
    assert 0.0 < values["adjacent_spread"] < values["relative_spread"]
    assert 10.0 < values["rms_slope_px_per_rad"] < 30.0


def test_fixed_camera_hand_lies_on_a_sphere(figures) -> None:
    _, checks = figures
    values = _values(checks, "Figures 2.5 and 2.6", "radius_spread_m")
    assert values["radius_spread_m"] < 1e-9


def test_fixed_camera_cross_sections_are_ellipses(figures) -> None:
    _, checks = figures
    values = _values(checks, "Figures 2.5 and 2.6", "max_discriminant")
    assert values["ellipse_fraction"] == 1.0
    assert values["max_discriminant"] < 0
    assert values["max_residual_px"] < 1e-6


def test_fixed_camera_crease_is_a_segment_where_det_j_changes_sign(figures) -> None:
    _, checks = figures
    values = _values(checks, "Figures 2.5 and 2.6", "sign_change_count")
    assert values["crease_count"] >= 1
    assert values["max_width_px"] < 1e-6
    assert values["sign_change_count"] == values["endpoint_count"] >= 2


def test_eye_in_hand_cross_sections_are_hyperbolas_of_an_open_surface(figures) -> None:
    _, checks = figures
    hyperbolas = _values(checks, "Figures 2.7 and 2.8", "min_discriminant")
    assert hyperbolas["hyperbola_fraction"] == 1.0
    assert hyperbolas["min_discriminant"] > 0
    assert hyperbolas["max_residual_px"] < 1e-6
    open_surface = _values(checks, "Figures 2.7 and 2.8", "unbounded_fraction")
    assert open_surface["unbounded_fraction"] == 1.0 and open_surface["min_depth_m"] > 0
    crease = _values(checks, "Figures 2.7 and 2.8", "crease_count")
    assert crease["crease_count"] >= 1 and crease["max_width_px"] < 1e-6


def test_eye_in_hand_view_fraction_is_reported_as_it_is(figures) -> None:
    _, checks = figures
    check = next(c for c in checks if "inside_fraction" in c.values)
    # Measured: the far landmark leaves the wrist camera's view over part of the quarter
    # revolution the report shows, and the check says so.
    assert 0.0 < check.values["inside_fraction"] < 1.0
    assert not check.holds


def test_2dof_positioning_succeeds_locally_and_from_anywhere(figures) -> None:
    _, checks = figures
    local = _values(checks, "Figure 3.2", "success_rate", index=0)
    assert local["success_rate"] >= 0.9
    full_range = _values(checks, "Figure 3.2", "success_rate", index=1)["success_rate"]
    assert full_range >= 0.9  # from anywhere in the ranges too: sweeps leave the limits


def test_six_dof_sequences_reach_their_goals(figures) -> None:
    _, checks = figures
    values = _values(checks, "Figure 3.3", "solved")
    assert values["solved"] == values["tasks"] == 2


def test_estimated_tangents_follow_the_exact_ones(figures) -> None:
    _, checks = figures
    values = _values(checks, "Figure 3.4", "median_cosine")
    assert values["median_cosine"] >= 0.9
    assert values["min_correlation"] >= 0.7
    assert values["steps"] >= 10


# ----- the files -----------------------------------------------------------------------------
def test_every_check_is_drawn_and_documented(figures) -> None:
    out_dir, checks = figures
    text = (out_dir / "figures.md").read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert set(links) == {c.file for c in checks if c.file is not None}
    for name in links:
        image = matplotlib.image.imread(out_dir / name)
        assert image.shape[0] > 200 and image.shape[1] > 400
    lines = text.splitlines()
    start = lines.index("| figure | the report says | holds |")
    rows = lines[start + 2 : lines.index("", start)]
    assert len(rows) == len(checks)
    assert all(row.count(" | ") == 2 for row in rows)  # pipes inside claims are escaped
    assert text.count("**Holds:**") == len(checks)
