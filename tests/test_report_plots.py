"""The bench report reads at a glance: summary.md says what it holds and what each column
means; the iteration axes turn logarithmic where the curves would pile up; legends sit
outside the panels and name the shaded bands; the Jacobian-tracking plot says what J u
is, how many coordinates it shows, and shares the error plot's step axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_gym.benchmarks.analysis import episode_plots, plotting, report
from pkm_gym.benchmarks.analysis.report import COLUMN_MEANINGS, summarise, summary_markdown


def _record(suite: str, controller: str, seed: int, iterations: int, env_kwargs=None) -> dict:
    errors = list(np.geomspace(50.0, 0.5, iterations + 1))
    return {
        "env": "pkm_gym/Puma560EyeToHand-v0",
        "env_kwargs": env_kwargs if env_kwargs is not None else {"n_joints": 3},
        "suite": suite,
        "controller": controller,
        "seed": seed,
        "success": True,
        "iterations": iterations,
        "final_px": errors[-1],
        "errors_px": errors,
        "joint_path_rad": 0.5,
        "jacobian_cosines": None,
        "wall_ms_per_step": 1.0,
        "failure": None,
        "phases": ["explore"] * 3 + ["servo"] * (iterations - 3),
        "events": [],
    }


def _records(longest: int) -> list[dict]:
    fast = [_record("easy 3j", "ibvs-exact", seed, 5) for seed in range(3)]
    slow = [_record("easy 3j", "pkm", seed, longest) for seed in range(3)]
    return fast + slow


@pytest.fixture
def figures(monkeypatch) -> list:
    """The figures the report saves, kept open for the test."""
    kept: list = []
    for module in (plotting, episode_plots):
        monkeypatch.setattr(module, "save_figure", lambda figure, path: kept.append(figure))
    return kept


def test_summary_md_has_a_heading_the_suites_and_the_column_meanings(tmp_path) -> None:
    records = _records(40) + [_record("far 2j", "pkm", 0, 9, env_kwargs={})]
    rows = report.write_report(records, tmp_path)
    text = (tmp_path / "summary.md").read_text()
    assert text.startswith("# Benchmark summary\n")
    assert "- easy 3j: `pkm_gym/Puma560EyeToHand-v0` (n_joints=3), 3 seeds, 6 episodes" in text
    assert "- far 2j: `pkm_gym/Puma560EyeToHand-v0`, 1 seeds, 1 episodes" in text
    table = summary_markdown(rows)
    assert table in text
    headers = [cell.strip() for cell in table.splitlines()[0].strip("|").split("|")]
    assert [name for name, _ in COLUMN_MEANINGS] == headers
    for name, meaning in COLUMN_MEANINGS:
        assert f"- {name}: {meaning}\n" in text
        assert len(meaning) > 5


@pytest.mark.parametrize(("longest", "scale"), [(200, "symlog"), (20, "linear")])
def test_iteration_axes_turn_logarithmic_where_curves_pile_up(figures, longest, scale) -> None:
    records = _records(longest)
    report.plot_error_vs_iteration(records, Path("unused.png"))
    report.plot_success_vs_budget(records, Path("unused.png"))
    for figure in figures:
        axis = figure.axes[0]
        assert axis.get_xscale() == scale
        assert axis.get_xlim()[1] == pytest.approx(longest)


def test_legends_sit_outside_the_panels_and_explain_the_bands(figures) -> None:
    records = _records(200)
    report.plot_error_vs_iteration(records, Path("unused.png"))
    report.plot_success_vs_budget(records, Path("unused.png"))
    report.plot_success_vs_threshold(records, Path("unused.png"))
    for figure in figures:
        assert all(axis.get_legend() is None for axis in figure.axes)  # none on the data
        (legend,) = figure.legends
        labels = [text.get_text() for text in legend.get_texts()]
        assert labels[:2] == ["ibvs-exact", "pkm"]
        assert figure.texts and len(figure.texts[0].get_text()) > 20  # the caption
    error_labels = [text.get_text() for text in figures[0].legends[0].get_texts()]
    assert any("shaded" in label for label in error_labels)
    assert "25th to 75th percentile" in figures[0].texts[0].get_text()


def _with_tangents(coordinates: int) -> dict:
    record = _record("easy 3j", "pkm", 0, 12)
    servo = sum(phase != "explore" for phase in record["phases"])
    values = np.arange(servo * coordinates, dtype=float).reshape(servo, coordinates)
    record["tangents"] = {"estimated": values.tolist(), "exact": (values + 1).tolist()}
    return record


@pytest.mark.parametrize("coordinates", [8, 2])
def test_tangent_plot_names_u_and_its_coordinates_on_the_error_plots_axis(
    figures, coordinates
) -> None:
    record = _with_tangents(coordinates)
    report.plot_tangents(record, Path("unused.png"))
    report.plot_episode_error(record, Path("unused.png"))
    tangents, errors = figures
    shown = min(3, coordinates)
    assert len(tangents.axes) == shown  # a 2-coordinate record (one point) has 2 panels
    title = tangents._suptitle.get_text()
    assert "step direction u = dq/|dq|" in title
    assert f"{shown} of the {coordinates} feature coordinates" in title
    assert [axis.get_title() for axis in tangents.axes][:2] == [
        "J u, coordinate x1 (point 1)",
        "J u, coordinate y1 (point 1)",
    ]
    for axis in tangents.axes:
        assert axis.get_xlim() == errors.axes[0].get_xlim()
        assert axis.get_xlabel() == errors.axes[0].get_xlabel() == "iteration (env step)"
        first_tangent_step = axis.lines[0].get_xdata()[0]
        assert first_tangent_step == 3  # the first step after the three exploring ones


def test_summarise_is_unchanged_by_the_document() -> None:
    rows = summarise(_records(40))
    assert summary_markdown(rows).splitlines()[0].startswith("| suite | controller | n |")
