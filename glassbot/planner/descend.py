"""Path extraction (the paper's Figure 10b): from the start, step to the cheapest of the 8 neighbours.

(The cost mode walks down its least costs the same way, the key of a neighbour being its least cost
plus the cost of the step into it: `descend_costs_padded`.)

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
from glassbot.planner import dijkstra
from glassbot.planner.costs import LETHAL, CostMap
from glassbot.planner.errors import PlanError
from glassbot.planner.layout import BoolGrid, CostGrid, check_cell, padded_blocked

CellPath = npt.NDArray[np.int32]  # (N, 2) rows and columns


@njit
def _descend(  # noqa: PLR0917 (a numba kernel: positional arrays)
    cost: CostGrid,
    grid: npt.NDArray[np.uint8],
    wp: int,
    start: int,
    allow_cut: bool,
    block_level: int,
    steps: tuple[int, int, int],
    out: CostGrid,
) -> int:
    """Walk down `cost` (flat, padded, row stride `wp`) from `start`; returns the number of cells in `out`.

    `grid` blocks where it is ``>= block_level`` (corner cutting). ``steps = (straight, diagonal,
    neutral)``: a neighbour's key is its cost plus the step into it, ``step x (neutral + grid)``, as
    the cost mode's search charges it; (0, 0, 0) makes the key the cost itself (Algorithm 3).
    Only neighbours of lower cost count. Returns -1 when a cell of positive cost has none.
    """
    straight = (wp, 1, -wp, -1)
    diagonal = (wp + 1, -wp + 1, -wp - 1, wp - 1)
    # The two straight neighbours each diagonal passes between.
    side_a = (wp, -wp, -wp, wp)
    side_b = (1, 1, -1, -1)
    step_s, step_d, neutral = steps
    cur = start
    n = 0
    out[n] = cur
    n += 1
    while cost[cur] > 0:
        best = -1
        best_key = np.int64(2**62)
        here = cost[cur]
        for k in range(4):
            nb = cur + straight[k]
            c = cost[nb]
            if 0 <= c < here:
                key = np.int64(c) + step_s * (neutral + np.int64(grid[nb]))
                if key < best_key:
                    best = nb
                    best_key = key
        for k in range(4):
            nb = cur + diagonal[k]
            c = cost[nb]
            cut = grid[cur + side_a[k]] >= block_level or grid[cur + side_b[k]] >= block_level
            if 0 <= c < here and (allow_cut or not cut):
                key = np.int64(c) + step_d * (neutral + np.int64(grid[nb]))
                if key < best_key:
                    best = nb
                    best_key = key
        if best < 0:
            return -1
        cur = best
        out[n] = cur
        n += 1
    return n


def _walk(
    costs_padded: CostGrid,
    start: Cell,
    grid: npt.NDArray[np.uint8],
    *,
    allow_cut: bool,
    block_level: int,
    steps: tuple[int, int, int],
    min_step: int,
) -> CellPath:
    hp, wp = costs_padded.shape
    if grid.shape != costs_padded.shape:
        raise ValueError(f"costs {costs_padded.shape} and grid {grid.shape} differ in shape")
    r, c = check_cell((hp - 2, wp - 2), start, "start")
    total = int(costs_padded[r + 1, c + 1])
    if total < 0:
        raise PlanError(f"start cell {(r, c)} has no cost: it is blocked or the goal cannot be reached")
    cost = np.ascontiguousarray(costs_padded, dtype=np.int32).reshape(-1)
    flat = np.empty(total // min_step + 1, dtype=np.int32)  # every step lowers the cost by min_step
    n = _descend(cost, grid.reshape(-1), wp, (r + 1) * wp + (c + 1), allow_cut, block_level, steps, flat)
    if n < 0:
        raise PlanError("costs are not a wavefront: a cell has no cheaper neighbour")
    rows, cols = np.divmod(flat[:n], wp)
    return np.stack((rows - 1, cols - 1), axis=1).astype(np.int32)


def descend_padded(
    costs_padded: CostGrid, start: Cell, blocked_padded: BoolGrid, *, allow_corner_cut: bool = False
) -> CellPath:
    """`descend` on padded arrays (see `layout`); returns map cells as an ``(N, 2)`` int32 array."""
    grid = np.ascontiguousarray(blocked_padded, dtype=np.bool_).view(np.uint8)
    return _walk(
        costs_padded, start, grid, allow_cut=allow_corner_cut, block_level=1, steps=(0, 0, 0), min_step=1
    )


def descend_costs_padded(least_padded: CostGrid, start: Cell, cell_costs_padded: CostMap) -> CellPath:
    """The cost mode's descent: from `start`, the step that the least costs of `dijkstra` were made of.

    The next cell is the neighbour minimising its least cost plus the cost of stepping into it, the
    minimum the search found, so the walk follows a least-cost path to the goal.
    """
    grid = np.ascontiguousarray(cell_costs_padded, dtype=np.uint8)
    steps = (dijkstra.STRAIGHT, dijkstra.DIAGONAL, dijkstra.NEUTRAL)
    return _walk(
        least_padded, start, grid, allow_cut=False, block_level=LETHAL, steps=steps, min_step=dijkstra.DELTA
    )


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
