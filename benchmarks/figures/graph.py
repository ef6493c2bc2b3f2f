"""The report's drawings of a 2-DOF PKM's graph (Figures 2.5/2.6 and 2.7/2.8): the image
point (x, y px) of a tracked point over a (J1, J2) grid, as a surface over J1 (deg), from
two views."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..analysis.plotting import save_figure
from .maps import GridSample


def plot_pkm_graph(
    sample: GridSample,
    j1: np.ndarray,
    colours: np.ndarray,
    views: tuple[tuple[float, float], tuple[float, float]],
    first_figure: int,
    title: str,
    path: Path,
    overlay: Callable[[plt.Axes], None] | None = None,
) -> None:
    """Draw ``sample`` over ``j1`` (rad) with per-cell RGBA ``colours`` (n1, n2, 4), once
    per (elevation, azimuth) in ``views`` (deg), the panels titled Figure 2.<first_figure>
    and the next; ``overlay(axis)`` adds lines to each panel."""
    j1_deg = np.degrees(np.broadcast_to(j1[:, None], sample.depths.shape))
    figure = plt.figure(figsize=(12, 5.6))
    for index, (elev, azim) in enumerate(views):
        axis = figure.add_subplot(1, 2, index + 1, projection="3d")
        axis.plot_surface(
            sample.pixels[..., 0],
            sample.pixels[..., 1],
            j1_deg,
            facecolors=colours,
            rcount=sample.depths.shape[0],
            ccount=sample.depths.shape[1],
            linewidth=0.1,
            edgecolor="k",
            shade=True,
        )
        if overlay is not None:
            overlay(axis)
        axis.view_init(elev=elev, azim=azim)
        axis.set_xlabel("image x (px)")
        axis.set_ylabel("image y (px)")
        axis.set_zlabel("J1 (deg)")
        axis.set_title(f"Figure 2.{first_figure + index}: view {index + 1}", fontsize=10)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    save_figure(figure, path)
