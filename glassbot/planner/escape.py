"""Start escape: a robot pressed against a wall starts inside the inflation; lead it out.

A start cell that is not blocked itself but lies within the inflation radius of a blocked cell has
no wavefront cost (inflated cells are blocked for the wavefront). Rather than refuse, we search
breadth-first (4-neighbours) from the start through cells that are not blocked *before* inflation,
no farther than ``planner.start_escape_m`` from the start, for the nearest cell (Euclidean, then fewest
steps, then search order) that is outside the inflation and has a cost, i.e. from which the goal can
be reached. The plan's grid path then begins with this escape: start → escape cell, and continues
with the descent from there. Pruning of the escape part checks line of sight over the raw (not
inflated) grid, since every cell of it is inflated by construction. A start in a truly blocked cell is
not escaped: it is an error (the map or the pose is wrong).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from glassbot.mapper.grid import Cell
from glassbot.planner.descend import CellPath
from glassbot.planner.layout import BoolGrid, CostGrid


def escape_path(
    raw_padded: BoolGrid, inflated_padded: BoolGrid, costs_padded: CostGrid, start: Cell, max_cells: float
) -> tuple[CellPath | None, int]:
    """Cells from `start` to the nearest cell outside the inflation that has a cost (None: none in reach).

    All arrays are padded (see `layout`); `start` and the path are map cells. The second value counts
    the cells outside the inflation that were in reach but have no cost (cut off from the goal), so
    the caller can tell "boxed in" from "unreachable".
    """
    sr, sc = start[0] + 1, start[1] + 1
    limit = max_cells * max_cells * (1.0 + 1e-9)
    parent: dict[tuple[int, int], tuple[int, int]] = {(sr, sc): (sr, sc)}
    queue = deque([(sr, sc)])
    best: tuple[float, tuple[int, int]] | None = None
    cut_off = 0
    while queue:
        r, c = queue.popleft()
        if not inflated_padded[r, c]:
            if costs_padded[r, c] < 0:
                cut_off += 1  # free, but cut off from the goal: keep searching through it
            else:
                d2 = float((r - sr) ** 2 + (c - sc) ** 2)
                if best is None or d2 < best[0]:
                    best = (d2, (r, c))
                continue  # a way out: no need to go through it
        for nr, nc in ((r + 1, c), (r, c + 1), (r - 1, c), (r, c - 1)):
            if (nr, nc) in parent or raw_padded[nr, nc]:
                continue
            if (nr - sr) ** 2 + (nc - sc) ** 2 > limit:
                continue
            parent[(nr, nc)] = (r, c)
            queue.append((nr, nc))
    if best is None:
        return None, cut_off
    cells = [best[1]]
    while cells[-1] != (sr, sc):
        cells.append(parent[cells[-1]])
    cells.reverse()
    return np.array(cells, dtype=np.int32).reshape(-1, 2) - 1, cut_off
