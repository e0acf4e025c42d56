"""Pruning (the paper's Figure 10c): keep only the waypoints motion control needs.

The paper removes "boxes that are not needed to control the robot's movement" without saying how;
we keep a waypoint only where line of sight breaks. From an anchor (first the start) the path is
followed while the straight segment from the anchor to the next cell stays clear; the last cell it
could see becomes a waypoint and the next anchor. The first and the last cell are always kept.

"Clear" means every cell of the segment's *supercover* is unblocked in the inflated grid: all cells
the segment between the two cell centres touches, including both cells beside a grid corner it passes
exactly through, so a shortcut never cuts a corner. Each shortcut replaces a piece of the grid path by
a straight segment, so the pruned path is never longer than the grid path.

The supercover walk compares, in exact integer arithmetic, where the segment next crosses a vertical
and a horizontal cell boundary (at parameters (2 ix + 1) / 2 nx and (2 iy + 1) / 2 ny).
"""

from __future__ import annotations

import numpy as np

from glassbot.jit import njit
from glassbot.mapper.grid import Cell
from glassbot.planner.descend import CellPath
from glassbot.planner.layout import BoolGrid, padded_blocked


@njit
def _supercover(  # noqa: PLR0917 (a numba kernel: positional arrays)
    r0: int, c0: int, r1: int, c1: int, out_r: CellPath, out_c: CellPath
) -> int:
    """The cells the segment between two cell centres touches, in order; returns their number."""
    nx = abs(c1 - c0)
    ny = abs(r1 - r0)
    sx = 1 if c1 > c0 else -1
    sy = 1 if r1 > r0 else -1
    r = r0
    c = c0
    n = 0
    out_r[n] = r
    out_c[n] = c
    n += 1
    ix = 0
    iy = 0
    while ix < nx or iy < ny:
        d = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx
        if d == 0:  # exactly through a corner: both side cells are touched
            out_r[n] = r
            out_c[n] = c + sx
            n += 1
            out_r[n] = r + sy
            out_c[n] = c
            n += 1
            r += sy
            c += sx
            ix += 1
            iy += 1
        elif d < 0:  # the vertical boundary comes first
            c += sx
            ix += 1
        else:
            r += sy
            iy += 1
        out_r[n] = r
        out_c[n] = c
        n += 1
    return n


@njit
def line_clear(blk: BoolGrid, r0: int, c0: int, r1: int, c1: int) -> bool:
    """True when no cell of the supercover from (r0, c0) to (r1, c1) of the 2-D `blk` is blocked."""
    nx = abs(c1 - c0)
    ny = abs(r1 - r0)
    sx = 1 if c1 > c0 else -1
    sy = 1 if r1 > r0 else -1
    r = r0
    c = c0
    if blk[r, c]:
        return False
    ix = 0
    iy = 0
    while ix < nx or iy < ny:
        d = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx
        if d == 0:
            if blk[r, c + sx] or blk[r + sy, c]:
                return False
            r += sy
            c += sx
            ix += 1
            iy += 1
        elif d < 0:
            c += sx
            ix += 1
        else:
            r += sy
            iy += 1
        if blk[r, c]:
            return False
    return True


@njit
def _prune(blk: BoolGrid, rows: CellPath, cols: CellPath, keep: CellPath) -> int:
    """Indices of the path cells to keep, into `keep`; returns how many."""
    n = rows.shape[0]
    keep[0] = 0
    m = 1
    anchor = 0
    for i in range(1, n - 1):
        if not line_clear(blk, rows[anchor], cols[anchor], rows[i + 1], cols[i + 1]):
            keep[m] = i
            m += 1
            anchor = i
    if n > 1:
        keep[m] = n - 1
        m += 1
    return m


def supercover(a: Cell, b: Cell) -> list[Cell]:
    """Every cell the segment between the centres of `a` and `b` touches, from `a` to `b`."""
    r0, c0, r1, c1 = int(a[0]), int(a[1]), int(b[0]), int(b[1])
    # One cell per boundary crossed, and one more at each corner passed exactly.
    size = abs(r1 - r0) + abs(c1 - c0) + 1 + min(abs(r1 - r0), abs(c1 - c0))
    out_r = np.empty(size, dtype=np.int32)
    out_c = np.empty(size, dtype=np.int32)
    n = _supercover(r0, c0, r1, c1, out_r, out_c)
    return [(int(out_r[k]), int(out_c[k])) for k in range(n)]


def prune_padded(path: CellPath, blocked_padded: BoolGrid) -> CellPath:
    """`prune` of an ``(N, 2)`` int32 array of map cells over a padded blocked grid (see `layout`)."""
    p = np.ascontiguousarray(path, dtype=np.int32).reshape(-1, 2)
    if p.shape[0] == 0:
        return p
    h, w = blocked_padded.shape[0] - 2, blocked_padded.shape[1] - 2
    if p[:, 0].min() < 0 or p[:, 1].min() < 0 or p[:, 0].max() >= h or p[:, 1].max() >= w:
        raise ValueError(f"path leaves the {h} x {w} grid")
    rows = p[:, 0] + 1
    cols = p[:, 1] + 1
    keep = np.empty(p.shape[0], dtype=np.int32)
    m = _prune(np.ascontiguousarray(blocked_padded, dtype=np.bool_), rows, cols, keep)
    return p[keep[:m]]


def prune(path: list[Cell], blocked: BoolGrid) -> list[Cell]:
    """The cells of `path` where line of sight over `blocked` breaks, plus its first and last cell."""
    if not path:
        return []
    pruned = prune_padded(np.array(path, dtype=np.int32), padded_blocked(blocked))
    return [(int(r), int(c)) for r, c in pruned]
