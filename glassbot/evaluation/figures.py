"""Pictures like the paper's Figures 13-15: the baseline, the raw-LRF map and the algorithm's map.

As in the paper, black is a cell with a high count (a likely obstacle) and the closer to white, the
lower; counts are shown on a log scale so that a few phantom hits stay visible next to a wall's
hundreds. The true glass is drawn as a thin line in the glass colour of `glassbot.sim.render`, with
the start (blue circle), the destination (red triangle) and the travelled path (arrow). The title of
each panel carries its Eq. 2 figures. matplotlib (extra `viz`) is imported only here.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot.evaluation.evaluate import WorldEval
from glassbot.fileio import atomic_writer
from glassbot.sim.drives import Trajectory
from glassbot.sim.render import GLASS_COLOUR, PATH_COLOUR, figure_class
from glassbot.sim.world import World


def _grey(counts: npt.NDArray[Any]) -> npt.NDArray[np.float64]:
    """1 (white) for no evidence, towards 0 (black) for the highest count, log scale."""
    c = np.maximum(np.asarray(counts, dtype=np.float64), 0.0)
    top = float(c.max())
    if top <= 0:
        return np.ones_like(c)
    out: npt.NDArray[np.float64] = 1.0 - np.log1p(c) / math.log1p(top)
    return out


def render_maps(
    path: str | os.PathLike[str], world: World, result: WorldEval, trajectory: Trajectory
) -> Path:
    """One PNG with three panels: (a) baseline, (b) only data from LRF, (c) LRF and the algorithm."""
    figure_cls = figure_class()
    maps = result.maps
    spec, (rows, cols) = maps.spec, maps.window
    res = spec.resolution
    x0 = spec.origin_x + cols.start * res
    y0 = spec.origin_y + rows.start * res
    h, w = maps.raw_hits.shape
    extent = (x0, x0 + w * res, y0, y0 + h * res)
    panels = (
        ("(a) baseline: panes made opaque", result.baseline.astype(np.float64), None),
        ("(b) only data from LRF", maps.raw_hits, result.raw),
        ("(c) LRF and the algorithm", maps.sdc, result.algorithm),
    )
    aspect = (extent[3] - extent[2]) / max(extent[1] - extent[0], 1e-9)
    panel_w = 4.2
    fig = figure_cls(figsize=(3 * panel_w + 0.6, panel_w * aspect + 1.3), dpi=110)
    s = world.segments
    for k, (name, counts, score) in enumerate(panels):
        ax = fig.add_subplot(1, 3, k + 1)
        grey = 1.0 - counts if score is None else _grey(counts)
        ax.imshow(
            grey, cmap="gray", vmin=0.0, vmax=1.0, origin="lower", extent=extent, interpolation="nearest"
        )
        for i in np.where(s.glass)[0]:
            ax.plot([s.ax[i], s.bx[i]], [s.ay[i], s.by[i]], color=GLASS_COLOUR, linewidth=1.0, alpha=0.8)
        ax.plot(trajectory.x, trajectory.y, color=PATH_COLOUR, linewidth=1.2)
        ax.annotate(
            "",
            xy=(trajectory.x[-1], trajectory.y[-1]),
            xytext=(trajectory.x[max(len(trajectory) - 8, 0)], trajectory.y[max(len(trajectory) - 8, 0)]),
            arrowprops={"arrowstyle": "->", "color": PATH_COLOUR, "linewidth": 1.5},
        )
        ax.plot([trajectory.x[0]], [trajectory.y[0]], "o", color="#1f4e9c", markersize=7)
        if "destination" in world.goals:
            g = world.goals["destination"]
            ax.plot([g.x], [g.y], "^", color="#c0392b", markersize=8)
        if score is not None:
            title = name + (
                f"\nEq. 2: {score.error_rate:.2f} % (paper baseline), {score.error_rate_truth:.2f} % (truth)"
                f"\nphantoms {score.phantoms}, glass recall {score.glass_recall:.2f}"
            )
        else:
            title = name + (
                f"\n{result.baseline_occupied} cells, {result.baseline_error_truth:.2f} % from the truth\n"
            )
        ax.set_title(title, fontsize=8)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    fig.suptitle(
        f"{result.world}, method {result.method} ({result.scans} scans); cell = {res * 100:g} cm", fontsize=9
    )
    fig.tight_layout()
    out = Path(path)
    with atomic_writer(out) as f:
        fig.savefig(f, format="png")
    return out
