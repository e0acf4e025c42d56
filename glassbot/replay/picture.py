"""A map alone (no world to draw it over): its classes as a raster, and the path the robot drove."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from glassbot.fileio import atomic_writer
from glassbot.mapper.grid import GridSpec
from glassbot.sim import render
from glassbot.types import Pose2D
from glassbot.viz.channels import known_window

# UNKNOWN, FREE, CANDIDATE, OBSTACLE
CLASS_COLOURS = ("#f0f0f0", "#ffffff", render.MAP_CANDIDATE_COLOUR, render.MAP_OBSTACLE_COLOUR)


def render_map(
    path: Path, classes: npt.NDArray[np.int8], grid: GridSpec, trail: list[Pose2D], title: str = ""
) -> Path:
    figure_cls = render.figure_class()
    from matplotlib.colors import ListedColormap  # noqa: PLC0415 (optional dependency)

    rs, cs = known_window(classes, margin=4) or (slice(0, grid.height), slice(0, grid.width))
    r = grid.resolution
    extent = (
        grid.origin_x + cs.start * r,
        grid.origin_x + cs.stop * r,
        grid.origin_y + rs.start * r,
        grid.origin_y + rs.stop * r,
    )
    w, h = extent[1] - extent[0], extent[3] - extent[2]
    scale = 8.0 / max(w, h, 1.0)
    fig = figure_cls(figsize=(w * scale + 1.0, h * scale + 1.0), dpi=120)
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(
        classes[rs, cs],
        origin="lower",
        extent=extent,
        cmap=ListedColormap(CLASS_COLOURS),
        vmin=-0.5,
        vmax=3.5,
        interpolation="nearest",
    )
    if trail:
        ax.plot([p.x for p in trail], [p.y for p in trail], color=render.PATH_COLOUR, linewidth=1.5)
        ax.plot([trail[0].x], [trail[0].y], "o", color="#1f4e9c", markersize=6)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, map frame)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or "map")
    fig.tight_layout()
    with atomic_writer(path) as f:
        fig.savefig(f, format="png")
    return path
