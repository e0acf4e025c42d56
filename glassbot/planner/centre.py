"""Cost mode: a waypoint in every doorway, and each waypoint moved to the middle of its opening.

**Pinches.** Where the least-cost path is nearer a possible obstacle than the robot's circumscribed
radius, the robot's corners may touch it depending on its heading: there it must drive down the
middle. Such places are the peaks of the cell cost along the grid path (a doorway: the cost climbs
towards the jambs and falls beyond them). `pinches` marks the first and the last cell of every
plateau that is a local maximum of the cost along the path and at least the cost at the circumscribed
radius + ``planner.margin_m``; pruning keeps them, so no shortcut crosses a doorway off its centre.

**Centring.** A grid cell is 15 cm: a doorway's middle can lie anywhere between two cell centres.
`centre_offsets` moves a waypoint across the path (to the neighbour direction nearest the normal of
the grid path there) to the vertex of the parabola through the costs of the cell and its two
neighbours that way, by at most half a step and only towards a neighbour that is not lethal. With
costs that depend on the distance to the nearer wall, a symmetric doorway puts the vertex exactly on
its centre line: between the two middle cells of an even opening, on the middle cell of an odd one.

Moving a waypoint by up to half a step towards a non-lethal neighbour keeps the robot's inscribed
circle clear: the midpoint of two non-lethal cell centres is at least 1.41 cells (0.21 m at 15 cm)
from every blocked square (docs/planner.md).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from glassbot.planner.costs import LETHAL, CostMap
from glassbot.planner.descend import CellPath


def pinches(path_costs: npt.NDArray[np.integer], threshold: int) -> npt.NDArray[np.bool_]:
    """Mask of the path cells that begin or end a local-maximum plateau of cost >= `threshold`."""
    vals = np.asarray(path_costs, dtype=np.int32)
    out = np.zeros(vals.shape[0], dtype=np.bool_)
    if vals.shape[0] == 0:
        return out
    change = np.flatnonzero(np.diff(vals) != 0)
    starts = np.concatenate(([0], change + 1))
    ends = np.concatenate((change, [vals.shape[0] - 1]))
    v = vals[starts]
    before = np.where(starts > 0, vals[np.maximum(starts - 1, 0)], -1)
    after = np.where(ends < vals.shape[0] - 1, vals[np.minimum(ends + 1, vals.shape[0] - 1)], -1)
    peak = (v >= threshold) & (before < v) & (after < v)
    out[starts[peak]] = True
    out[ends[peak]] = True
    return out


def _normal(path: CellPath, i: int) -> tuple[int, int]:
    """The 8-neighbour direction nearest the normal of the grid path at index `i` ((0, 0): none)."""
    a = path[max(i - 1, 0)]
    b = path[min(i + 1, path.shape[0] - 1)]
    tr, tc = int(b[0] - a[0]), int(b[1] - a[1])
    if tr == 0 and tc == 0:
        return 0, 0
    k = round(math.atan2(-tc, tr) / (math.pi / 4))  # the normal (-tc, tr) as (row, col), in eighths
    return round(math.sin(k * math.pi / 4)), round(math.cos(k * math.pi / 4))


def centre_offsets(
    costs_padded: CostMap, path: CellPath, indices: npt.NDArray[np.int32]
) -> npt.NDArray[np.float64]:
    """``(K, 2)`` row/column offsets in cells that centre the path cells at `indices` (see the module doc)."""
    out = np.zeros((indices.shape[0], 2), dtype=np.float64)
    for k, i in enumerate(indices.tolist()):
        r, c = int(path[i, 0]) + 1, int(path[i, 1]) + 1
        c0 = int(costs_padded[r, c])
        if c0 >= LETHAL:
            continue
        nr, nc = _normal(path, i)
        if nr == 0 and nc == 0:
            continue
        minus = int(costs_padded[r - nr, c - nc])
        plus = int(costs_padded[r + nr, c + nc])
        curvature = minus - 2 * c0 + plus
        if curvature <= 0:
            continue
        u = max(-0.5, min(0.5, (minus - plus) / (2.0 * curvature)))
        if (u > 0 and plus >= LETHAL) or (u < 0 and minus >= LETHAL):
            continue
        out[k] = (u * nr, u * nc)
    return out
