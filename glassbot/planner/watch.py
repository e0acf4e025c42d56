"""Is a plan still good? Check the grid path against a newer map without replanning.

The daemon keeps the original (unpruned) grid path of a plan and, after each map update, asks whether
a cell of it is now blocked or within the inflation radius of a blocked cell, the same test the
planner used. Only the disk around each path cell is looked at, so the check costs
``path length × disk size`` cells, not a pass over the map.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.planner.descend import CellPath
from glassbot.planner.layout import BoolGrid


@njit
def first_blocked_cell(  # noqa: PLR0917 (a numba kernel: positional arrays)
    classes: npt.NDArray[np.int8],
    table: BoolGrid,
    rows: CellPath,
    cols: CellPath,
    disk_r: CellPath,
    disk_c: CellPath,
    bare_until: int,
    begin: int,
    planned: BoolGrid,
) -> int:
    """Index of the first path cell from `begin` that is blocked or inflated under `table`; -1: none.

    Cells before `bare_until` (a start escape, inside the inflation by design) are only checked for
    being blocked themselves. Values that are not a class count as blocked. A non-empty `planned`
    (H, W) marks the cells blocked when the path was planned on where in them the obstacles lie
    (`glassbot.planner.surfaces`): the path may pass nearer them than the disk, so only a cell
    blocked since, or the path's own, stops it.
    """
    h, w = classes.shape
    n_classes = table.shape[0]
    known = planned.shape[0] == h and planned.shape[1] == w
    for i in range(begin, rows.shape[0]):
        r = rows[i]
        c = cols[i]
        n_off = 1 if i < bare_until else disk_r.shape[0]
        for k in range(n_off):
            rr = r + disk_r[k] if i >= bare_until else r
            cc = c + disk_c[k] if i >= bare_until else c
            if rr < 0 or rr >= h or cc < 0 or cc >= w:
                continue
            v = classes[rr, cc]
            if v < 0 or v >= n_classes or table[v]:
                if known and planned[rr, cc] and (rr != r or cc != c):
                    continue
                return i
    return -1
