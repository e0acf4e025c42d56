"""Cost mode's wavefront: the least cost of every cell to the goal over the cell costs, 8-connected.

Where Algorithm 3 counts steps, this sums what each step costs: entering a cell of cost c costs
``(NEUTRAL + c) x STRAIGHT`` for a step up, down, left or right and ``(NEUTRAL + c) x DIAGONAL`` for
a diagonal one (17 / 12 = 1.417, √2 to 0.2 %); NEUTRAL = 50 is NavFn's neutral cost, so a cell at
the cost cap is six free cells' worth. A diagonal step is allowed only when both cells it passes
between are below LETHAL (no corner cutting), the rule the descent follows too. Lethal cells are never
entered. Costs are int32; lethal and unreachable cells get -1.

The queue is Dinitz's bucket queue: a cell of cost d waits in bucket ``d // Δ`` with Δ the cheapest
step (12 x 50). Every step costs at least Δ, so no cell in the current bucket can lower another in
it: the bucket's cells are final in any order, and nothing is added to a bucket while it is worked
through. The queue is a ring of 16 buckets (the dearest step spans fewer than 10), each a plain array
of cell indices, read in the order written (the wave's order, as a BFS queue). A cell whose cost
falls is written again into its new, earlier bucket; its old entry is skipped when it comes up (its
cost no longer belongs there). No heap, no comparisons, no unlinking: the search is O(cells).
(Measured on the 1000 x 1000 bench map: a doubly linked list per bucket with decrease-key ran 1.5x
slower, a function call per relaxation 8x, an 8-neighbour loop with its own corner tests 1.2x.)
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.mapper.grid import Cell
from glassbot.planner.costs import LETHAL, CostMap
from glassbot.planner.errors import PlanError
from glassbot.planner.layout import CostGrid, check_cell

STRAIGHT = 12
DIAGONAL = 17
NEUTRAL = 50
DELTA = STRAIGHT * NEUTRAL  # the cheapest step
N_BUCKETS = 16  # ≥ the dearest step / DELTA + 1 (17 x 302 / 600 + 1 = 9.6)
_UNSEEN = np.int32(2**31 - 1)
_BLOCKED = np.int32(-2)
# Costs stay below this so that one more step never overflows int32 (a path of ~400 000 dear cells).
_LIMIT = 2**31 - 1 - 2 * DIAGONAL * (NEUTRAL + LETHAL)


@njit
def _search(  # noqa: PLR0917 (a numba kernel: positional arrays)
    cost: CostMap, wp: int, goal: int, dist: CostGrid, stacks: npt.NDArray[np.int32], tops: CostGrid
) -> int:
    """Least costs to `goal` over flat padded `cost` (row stride `wp`); returns the cells reached, -1
    when a cost would overflow int32, -2 when a bucket overflows its stack (`stacks` is too small)."""
    n = cost.shape[0]
    room = stacks.shape[1]
    for k in range(n):
        dist[k] = _BLOCKED if cost[k] >= LETHAL else _UNSEEN
    for b in range(N_BUCKETS):
        tops[b] = 0
    straight = (wp, 1, -wp, -1)  # up, right, down, left
    diagonal = (wp + 1, -wp + 1, -wp - 1, wp - 1)  # each between straight k and k + 1
    dist[goal] = 0
    stacks[0, 0] = goal
    tops[0] = 1
    bucket = 0
    idle = 0
    while idle < N_BUCKETS:  # a whole turn of the ring empty: done
        slot = bucket & (N_BUCKETS - 1)
        count = tops[slot]
        if count == 0:
            idle += 1
            bucket += 1
            continue
        idle = 0
        # Steps cost at least DELTA: nothing lands in this bucket while it is processed.
        entries = stacks[slot]
        for i in range(count):
            x = entries[i]
            d = dist[x]
            if d // DELTA != bucket:
                continue  # a stale entry: x was lowered into an earlier bucket and is final
            if d > _LIMIT:
                return -1
            # Every neighbour steps *into* x on its way to the goal: the step costs x's weight.
            weight = NEUTRAL + np.int32(cost[x])
            nd = d + STRAIGHT * weight
            b = (nd // DELTA) & (N_BUCKETS - 1)  # the same bucket for all four
            t = tops[b]
            if t + 4 > room:
                return -2
            out = stacks[b]
            free = 0
            for k in range(4):
                nb = x + straight[k]
                dv = dist[nb]
                if dv != _BLOCKED:
                    free |= 1 << k
                    if nd < dv:
                        dist[nb] = nd
                        out[t] = nb
                        t += 1
            tops[b] = t
            # A diagonal only where both cells it passes between are not lethal (no corner cutting).
            pairs = free & ((free >> 1) | ((free & 1) << 3))
            if pairs:
                nd = d + DIAGONAL * weight
                b = (nd // DELTA) & (N_BUCKETS - 1)
                t = tops[b]
                if t + 4 > room:
                    return -2
                out = stacks[b]
                for k in range(4):
                    if (pairs >> k) & 1:
                        nb = x + diagonal[k]
                        if nd < dist[nb]:
                            dist[nb] = nd
                            out[t] = nb
                            t += 1
                tops[b] = t
        tops[slot] = 0
        bucket += 1
    reached = 0
    for k in range(n):
        v = dist[k]
        if v < 0 or v == _UNSEEN:  # lethal (-2) or never reached
            dist[k] = -1
        else:
            reached += 1
    return reached


def least_costs_padded(costs_padded: CostMap, goal: Cell) -> CostGrid:
    """The least cost of every cell to `goal` over padded cell costs (see `layout`); -1: lethal or cut off.

    Raises `PlanError` when the goal cell is lethal, ValueError when it is outside the grid.
    """
    hp, wp = costs_padded.shape
    r, c = check_cell((hp - 2, wp - 2), goal, "goal")
    if costs_padded[r + 1, c + 1] >= LETHAL:
        raise PlanError(f"goal cell {(r, c)} is lethal")
    if hp * wp >= 2**31:
        raise ValueError(f"grid of {hp - 2} x {wp - 2} cells is too large for int32 cell indices")
    cost = np.ascontiguousarray(costs_padded, dtype=np.uint8).reshape(-1)
    dist = np.empty(hp * wp, dtype=np.int32)
    tops = np.empty(N_BUCKETS, dtype=np.int32)
    # A bucket holds about one wave of the search: a few times the grid's perimeter is ample, and a
    # bucket that overflows makes the search run again with twice the room.
    room = 8 * (hp + wp)
    while True:
        stacks = np.empty((N_BUCKETS, room), dtype=np.int32)
        found = _search(cost, wp, (r + 1) * wp + (c + 1), dist, stacks, tops)
        if found != -2:
            break
        room *= 2
    if found < 0:
        raise PlanError("the path costs overflow int32: the map is too large for the cost mode")
    return dist.reshape(hp, wp)


def least_costs(costs: CostMap, goal: Cell) -> CostGrid:
    """`least_costs_padded` over ``(H, W)`` cell costs (the outside counts as blocked)."""
    c = np.asarray(costs, dtype=np.uint8)
    if c.ndim != 2:
        raise ValueError(f"a grid must be 2-D, got shape {c.shape}")
    padded = np.full((c.shape[0] + 2, c.shape[1] + 2), LETHAL + 1, dtype=np.uint8)
    padded[1:-1, 1:-1] = c
    return least_costs_padded(padded, goal)[1:-1, 1:-1]
