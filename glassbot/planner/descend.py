"""Path extraction (the paper's Figure 10b): from the start, step to the cheapest of the 8 neighbours.

Every step goes to the neighbour with the lowest wavefront cost. With 4-connected BFS costs a cell of
cost k > 0 always has a 4-neighbour of cost k - 1, so the cost falls strictly at every step and the
walk ends at the goal (cost 0) after at most cost(start) steps.

Corner cutting is forbidden: a diagonal step is taken only when both cells it passes between are
unblocked, because the robot's body would otherwise sweep the corner of a blocked (inflated) cell.
The paper's Figure 10b does cut the corner at the end of its wall; ``allow_corner_cut=True`` gives
that behaviour, for reproducing the figure only.

Tie-break (deterministic): the lowest cost wins; among equal costs a straight step beats a diagonal
one (it is shorter), and then the first in the order up, right, down, left for straight steps and
up-right, down-right, down-left, up-left for diagonals ("up" is row + 1, i.e. +y).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.mapper.grid import Cell
from glassbot.planner.errors import PlanError
from glassbot.planner.layout import BoolGrid, CostGrid, check_cell, padded_blocked

CellPath = npt.NDArray[np.int32]  # (N, 2) rows and columns


@njit
def _descend(  # noqa: PLR0917 (a numba kernel: positional arrays)
    cost: CostGrid, blk: BoolGrid, wp: int, start: int, allow_cut: bool, out: CostGrid
) -> int:
    """Walk down `cost` (flat, padded, row stride `wp`) from `start`; returns the number of cells in `out`.

    Returns -1 when a cell of positive cost has no cheaper neighbour (costs not from a wavefront).
    """
    straight = (wp, 1, -wp, -1)
    diagonal = (wp + 1, -wp + 1, -wp - 1, wp - 1)
    # The two straight neighbours each diagonal passes between.
    side_a = (wp, -wp, -wp, wp)
    side_b = (1, 1, -1, -1)
    cur = start
    n = 0
    out[n] = cur
    n += 1
    while cost[cur] > 0:
        best = -1
        best_cost = cost[cur]
        for k in range(4):
            nb = cur + straight[k]
            c = cost[nb]
            if c >= 0 and c < best_cost:
                best = nb
                best_cost = c
        for k in range(4):
            nb = cur + diagonal[k]
            c = cost[nb]
            if c >= 0 and c < best_cost and (allow_cut or not (blk[cur + side_a[k]] or blk[cur + side_b[k]])):
                best = nb
                best_cost = c
        if best < 0:
            return -1
        cur = best
        out[n] = cur
        n += 1
    return n


def descend_padded(
    costs_padded: CostGrid, start: Cell, blocked_padded: BoolGrid, *, allow_corner_cut: bool = False
) -> CellPath:
    """`descend` on padded arrays (see `layout`); returns map cells as an ``(N, 2)`` int32 array."""
    hp, wp = costs_padded.shape
    if blocked_padded.shape != costs_padded.shape:
        raise ValueError(f"costs {costs_padded.shape} and blocked {blocked_padded.shape} differ in shape")
    r, c = check_cell((hp - 2, wp - 2), start, "start")
    steps = int(costs_padded[r + 1, c + 1])
    if steps < 0:
        raise PlanError(f"start cell {(r, c)} has no cost: it is blocked or the goal cannot be reached")
    cost = np.ascontiguousarray(costs_padded, dtype=np.int32).reshape(-1)
    blk = np.ascontiguousarray(blocked_padded, dtype=np.bool_).reshape(-1)
    flat = np.empty(steps + 1, dtype=np.int32)
    n = _descend(cost, blk, wp, (r + 1) * wp + (c + 1), allow_corner_cut, flat)
    if n < 0:
        raise PlanError("costs are not a wavefront: a cell has no cheaper neighbour")
    rows, cols = np.divmod(flat[:n], wp)
    return np.stack((rows - 1, cols - 1), axis=1).astype(np.int32)


def descend(costs: CostGrid, start: Cell, blocked: BoolGrid, *, allow_corner_cut: bool = False) -> list[Cell]:
    """The cells from `start` to the goal, each the cheapest 8-neighbour of the one before.

    `costs` is a `wavefront` over `blocked`. Raises `PlanError` when the start has no cost.
    """
    if np.shape(costs) != np.shape(blocked):
        raise ValueError(f"costs {np.shape(costs)} and blocked {np.shape(blocked)} differ in shape")
    cp = np.full((costs.shape[0] + 2, costs.shape[1] + 2), -1, dtype=np.int32)
    cp[1:-1, 1:-1] = costs
    path = descend_padded(cp, start, padded_blocked(blocked), allow_corner_cut=allow_corner_cut)
    return [(int(r), int(c)) for r, c in path]
