"""Pruning (the paper's Figure 10c): keep only the waypoints motion control needs.

The paper removes "boxes that are not needed to control the robot's movement" without saying how;
we keep a waypoint only where line of sight breaks. From an anchor (first the start) the path is
followed while the straight segment from the anchor to the next cell stays clear; the last cell it
could see becomes a waypoint and the next anchor. The first and the last cell are always kept.

"Clear" means every cell of the segment's *supercover* is unblocked in the inflated grid: all cells
the segment between the two cell centres touches, including both cells beside a grid corner it passes
exactly through, so a shortcut never cuts a corner. Each shortcut replaces a piece of the grid path by
a straight segment, so the pruned path is never longer than the grid path.

Over the cost mode's cell costs the same walk asks more. A shortcut may touch no cell dearer than
the dearest cell the path it replaces touches (its cells, and the two beside each diagonal step), so
it never cuts into a wall's cost band (or the lethal cells) further than the least-cost path did.
And it may cost no more to drive (the cell costs integrated along it, with 10 % slack: the integral is
sampled) than the piece of path it replaces, whose cost the least costs give: a path that first
leaves a wall's cost band is not straightened back along the wall. On a blocked grid (0 free,
1 blocked) the first rule is the one above, and the second does not apply.

The walk is the mapper's Figure 9 rasterisation (`glassbot.mapper.geometry.supercover`, exact
integer arithmetic) with its `corners` switch on.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.mapper.geometry import IntArray, supercover, supercover_size
from glassbot.mapper.grid import Cell
from glassbot.planner import dijkstra
from glassbot.planner.descend import CellPath
from glassbot.planner.layout import BoolGrid, padded_blocked


@njit
def _within(  # noqa: PLR0917 (a numba kernel)
    grid: npt.NDArray[Any], r0: int, c0: int, r1: int, c1: int, limit: int, line: IntArray
) -> bool:
    """No cell of the supercover from (r0, c0) to (r1, c1) of the 2-D `grid` exceeds `limit`; `line` is
    a buffer of at least `supercover_size(..., corners=True)` cells."""
    h, w = grid.shape
    flat = grid.ravel()  # a view of a C-contiguous grid
    n = supercover(r0, c0, r1, c1, w, h, line, True)
    for k in range(n):
        v = line[k]
        if v < 0 or flat[v] > limit:  # off the grid counts as blocked
            return False
    return True


@njit
def line_clear(blk: BoolGrid, r0: int, c0: int, r1: int, c1: int) -> bool:
    """True when no cell of the supercover from (r0, c0) to (r1, c1) of the 2-D `blk` is blocked."""
    line = np.empty(supercover_size(r0, c0, r1, c1, True), dtype=np.int64)
    return _within(blk, r0, c0, r1, c1, 0, line)


# A shortcut may cost this much more than the path it replaces: the sampled integral is rough to a few
# per cent, and a shortcut along a wall's cost band instead of away from it costs 2-5 times as much.
SLACK = 1.1


@njit
def _segment_weight(  # noqa: PLR0917 (a numba kernel: positional arguments)
    grid: npt.NDArray[np.uint8], r0: int, c0: int, r1: int, c1: int, neutral: int
) -> float:
    """The integral of ``neutral + cell cost`` along the segment between two cell centres (in cell
    lengths), sampled twice a cell: what driving it costs in the cost mode's units."""
    dr = r1 - r0
    dc = c1 - c0
    length = math.sqrt(dr * dr + dc * dc)
    n = max(1, math.ceil(2.0 * length))
    total = 0.0
    for k in range(n):
        t = (k + 0.5) / n
        total += neutral + grid[round(r0 + t * dr), round(c0 + t * dc)]
    return total * length / n


@njit
def _step_touches(grid: npt.NDArray[np.uint8], rows: CellPath, cols: CellPath, j: int) -> int:
    """The dearest cell the grid path's step into cell `j` touches: the cell, and for a diagonal step
    the two cells beside the corner it passes."""
    top = int(grid[rows[j], cols[j]])
    if rows[j] != rows[j - 1] and cols[j] != cols[j - 1]:
        top = max(top, int(grid[rows[j - 1], cols[j]]), int(grid[rows[j], cols[j - 1]]))
    return top


@njit
def _prune(  # noqa: PLR0917 (a numba kernel: positional arrays)
    grid: npt.NDArray[np.uint8],
    rows: CellPath,
    cols: CellPath,
    force: npt.NDArray[np.uint8],
    least: npt.NDArray[np.int32],
    steps: tuple[int, int],
    keep: CellPath,
) -> int:
    """Indices of the path cells to keep, into `keep`; returns how many.

    A shortcut from the anchor may touch no cell dearer than the dearest cell the path it replaces
    touches (on a blocked grid, 0/1, that is "no blocked cell"); path cells with `force` set are kept
    anyway.
    With the cost mode's `least` costs (2-D, padded; empty otherwise) and ``steps = (straight step,
    neutral)``, a shortcut must also cost no more to drive than the path it replaces (10 % slack).
    """
    n = rows.shape[0]
    h, w = grid.shape
    line = np.empty(h + w + min(h, w) + 1, dtype=np.int64)  # the longest segment on the grid
    keep[0] = 0
    m = 1
    anchor = 0
    weighed = least.shape[0] > 0
    straight, neutral = steps
    limit = int(grid[rows[0], cols[0]])  # the dearest cell the path touches from the anchor to i + 1
    if n > 1:
        limit = max(limit, _step_touches(grid, rows, cols, 1))
    for i in range(1, n - 1):
        j = i + 1
        limit = max(limit, _step_touches(grid, rows, cols, j))
        ok = force[i] == 0 and _within(grid, rows[anchor], cols[anchor], rows[j], cols[j], limit, line)
        if ok and weighed:
            path = (least[rows[anchor], cols[anchor]] - least[rows[j], cols[j]]) / straight
            ok = _segment_weight(grid, rows[anchor], cols[anchor], rows[j], cols[j], neutral) <= SLACK * path
        if not ok:
            keep[m] = i
            m += 1
            anchor = i
            limit = max(int(grid[rows[i], cols[i]]), _step_touches(grid, rows, cols, j))
    if n > 1:
        keep[m] = n - 1
        m += 1
    return m


def prune_indices(
    path: CellPath,
    grid_padded: npt.NDArray[Any],
    force: npt.NDArray[np.bool_] | None = None,
    least_padded: npt.NDArray[np.int32] | None = None,
) -> npt.NDArray[np.int32]:
    """Indices into `path` (``(N, 2)`` int32 map cells) of the cells `prune` keeps, over a padded grid.

    `grid_padded` is a blocked grid (bool) or the cost mode's cell costs (uint8); `force` marks path
    cells to keep whatever the line of sight (the cost mode's pinches); `least_padded`, the cost
    mode's least costs along which `path` descends, makes a shortcut cost no more than the path.
    """
    p = np.ascontiguousarray(path, dtype=np.int32).reshape(-1, 2)
    if p.shape[0] == 0:
        return np.zeros(0, dtype=np.int32)
    h, w = grid_padded.shape[0] - 2, grid_padded.shape[1] - 2
    if p[:, 0].min() < 0 or p[:, 1].min() < 0 or p[:, 0].max() >= h or p[:, 1].max() >= w:
        raise ValueError(f"path leaves the {h} x {w} grid")
    rows = p[:, 0] + 1
    cols = p[:, 1] + 1
    keep = np.empty(p.shape[0], dtype=np.int32)
    grid = np.ascontiguousarray(grid_padded)
    if grid.dtype == np.bool_:
        grid = grid.view(np.uint8)
    must = np.zeros(p.shape[0], dtype=np.uint8) if force is None else force.astype(np.uint8)
    least = np.zeros((0, 0), dtype=np.int32) if least_padded is None else least_padded
    steps = (dijkstra.STRAIGHT, dijkstra.NEUTRAL)
    m = _prune(grid, rows, cols, must, np.ascontiguousarray(least, dtype=np.int32), steps, keep)
    return keep[:m]


def prune_padded(
    path: CellPath, grid_padded: npt.NDArray[Any], force: npt.NDArray[np.bool_] | None = None
) -> CellPath:
    """`prune` of an ``(N, 2)`` int32 array of map cells over a padded grid (see `prune_indices`)."""
    p = np.ascontiguousarray(path, dtype=np.int32).reshape(-1, 2)
    return p[prune_indices(p, grid_padded, force)]


def prune(path: list[Cell], blocked: BoolGrid) -> list[Cell]:
    """The cells of `path` where line of sight over `blocked` breaks, plus its first and last cell."""
    if not path:
        return []
    pruned = prune_padded(np.array(path, dtype=np.int32), padded_blocked(blocked))
    return [(int(r), int(c)) for r, c in pruned]
