"""What the report's figures share: pyplot on the Agg backend, imported by the first
plot; figures at ``DPI``, written whole or not at all; the iteration axis, linear then
logarithmic; and a figure of a panel per suite with a line per controller."""

from __future__ import annotations

import functools
import textwrap
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from pkm_gym.files.atomic_files import atomic_path

from .summary_rows import controllers, groups, suites

if TYPE_CHECKING:
    import matplotlib.pyplot as plt


#: The resolution of the saved figures (dots per inch).
DPI = 110


@functools.cache
def _pyplot() -> ModuleType:
    """matplotlib's pyplot, on the Agg backend: imported by the first plot, not with this
    module, so that a bench run imports matplotlib only for its report."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot

    return matplotlib.pyplot


def subplots(*args: Any, **kwargs: Any) -> tuple[plt.Figure, Any]:
    """pyplot's ``subplots`` at ``DPI``: laid out at the resolution it is saved at, a
    figure's text is measured once for both (a tenth less drawing time than at 100 dpi)."""
    return _pyplot().subplots(*args, dpi=DPI, **kwargs)


#: A controller's colour in the plots: RGBA.
Colour = tuple[float, float, float, float]


def _grid(count: int, columns: int = 3) -> tuple[plt.Figure, np.ndarray]:
    """A figure of ``count`` panels, ``columns`` a row at most (those left over hidden),
    and its axes in a flat array."""
    columns = min(count, columns)
    rows = -(-count // columns)
    figure, axes = subplots(rows, columns, figsize=(5 * columns, 3.6 * rows), squeeze=False)
    for axis in axes.ravel()[count:]:
        axis.set_visible(False)
    return figure, axes.ravel()


#: Iteration axes turn logarithmic past this many steps (linear below it), so that
#: controllers that finish in a few steps do not pile up at the left of a 200-step axis.
LINEAR_STEPS = 10


def iteration_axis(axis: plt.Axes, last: float) -> None:
    """Make ``axis``'s x an iteration axis up to ``last``: linear to ``LINEAR_STEPS``, then
    logarithmic, where it reaches further than three times that."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    if last <= 3 * LINEAR_STEPS:
        axis.set_xlim(0, max(last, 1))
        return
    axis.set_xscale("symlog", linthresh=LINEAR_STEPS, linscale=1.0)
    ticks = [t for t in (0, 2, 4, 6, 8, 10, 20, 50, 100, 200, 500, 1000, 2000) if t <= last]
    axis.xaxis.set_major_locator(FixedLocator(ticks))
    axis.xaxis.set_major_formatter(ScalarFormatter())
    axis.xaxis.set_minor_formatter(NullFormatter())
    axis.set_xlim(0, last)


def plot_per_suite(
    records: list[dict[str, Any]],
    path: Path,
    draw: Callable[[plt.Axes, list[dict[str, Any]], Colour, str, float], None],
    finish: Callable[[plt.Axes, str], None],
    caption: str = "",
    extra_legend: list | None = None,
    columns: int = 3,
) -> None:
    """A panel per suite: ``draw(axis, episodes, colour, controller, width)`` for each
    controller that ran on it (a colour of its own, up to 20; the first drawn widest, so
    that a later line on top of it leaves it showing), then ``finish(axis, suite)``; one
    legend for the figure, right of the panels (with ``extra_legend`` handles after the
    controllers), and ``caption`` below them; ``columns`` panels a row at most."""
    shown, names = suites(records), controllers(records)
    figure, axes = _grid(len(shown), columns)
    grouped = groups(records)
    palette = _pyplot().get_cmap("tab10" if len(names) <= 10 else "tab20")  # tab10: the C0-C9 cycle
    for axis, suite in zip(axes, shown, strict=False):
        for colour, name in enumerate(names):
            episodes = grouped.get((suite, name))
            if episodes:
                width = max(1.0, 2.4 - 0.3 * colour)
                draw(axis, episodes, palette(colour % palette.N), name, width)
        finish(axis, suite)
        axis.set_title(suite, fontsize=9)
        axis.grid(alpha=0.3)
    handles: dict[str, Any] = {}
    for axis in axes[: len(shown)]:
        for handle, label in zip(*axis.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    for handle in extra_legend or []:
        handles.setdefault(handle.get_label(), handle)
    figure.tight_layout()
    figure.legend(
        list(handles.values()),
        list(handles),
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
        fontsize=8,
        frameon=False,
    )
    if caption:
        text = "\n".join(textwrap.wrap(caption, 45 * min(len(shown), columns) + 40))
        figure.text(0.01, 0.0, text, fontsize=8, va="top", ha="left")
    save_figure(figure, path)


def save_figure(figure: plt.Figure, path: Path) -> None:
    """Write ``figure`` as a PNG at ``path`` (whole or not at all, legends and captions
    outside the axes included) and close it."""
    try:
        with atomic_path(path) as temporary:
            figure.savefig(temporary, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
    finally:
        _pyplot().close(figure)
