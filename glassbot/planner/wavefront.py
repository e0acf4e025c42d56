"""The Wavefront-propagation of the paper's Algorithm 3: the cost of every cell to the goal.

Algorithm 3, with Table 2's terms::

    1  W_0 ← X_G (the goal cell), i ← 0
    2  W_{i+1} ← ∅; for every x in W_i: Φ(x) = i, and insert all unexplored neighbours of x in W_{i+1}
    3  if W_{i+1} = ∅: terminate
    4  else i ← i + 1, go to 2

"All unexplored neighbours of x" are the non-obstacle cells not yet propagated among its four
neighbours (up, down, left, right), so this is a breadth-first search from the goal and Φ is the
4-connected step distance. Here the waves live in one preallocated int32 queue: W_i is the slice
``queue[head:wave_end]`` and W_{i+1} is appended behind it, so "insert" is a store and "unexplored" is
one load. A cell is marked when it is inserted (not when its wave is processed), which is what keeps
a cell out of a wave twice. Costs are int32; blocked and unreachable cells are -1. O(cells).
"""

from __future__ import annotations

import numpy as np

from glassbot.jit import njit
from glassbot.mapper.grid import Cell
from glassbot.planner.errors import PlanError
from glassbot.planner.layout import BoolGrid, CostGrid, check_cell, interior, padded_blocked

_BLOCKED = -2  # in the kernel only: never enter; becomes -1 (unreachable) at the end
_UNSEEN = -1


@njit
def _propagate(blk: BoolGrid, wp: int, goal: int, cost: CostGrid, queue: CostGrid) -> int:
    """Algorithm 3 over flat padded arrays (row stride `wp`); returns the number of cells reached."""
    n = blk.shape[0]
    for k in range(n):
        cost[k] = _BLOCKED if blk[k] else _UNSEEN
    cost[goal] = 0  # W_0 = X_G
    queue[0] = goal
    head = 0
    tail = 1
    i = 0
    while head < tail:  # W_i = queue[head:wave_end] is not empty
        wave_end = tail
        nxt = i + 1
        while head < wave_end:
            x = queue[head]
            head += 1
            # The four neighbours; the blocked border means none is out of the array.
            nb = x - wp
            if cost[nb] == _UNSEEN:
                cost[nb] = nxt
                queue[tail] = nb
                tail += 1
            nb = x - 1
            if cost[nb] == _UNSEEN:
                cost[nb] = nxt
                queue[tail] = nb
                tail += 1
            nb = x + 1
            if cost[nb] == _UNSEEN:
                cost[nb] = nxt
                queue[tail] = nb
                tail += 1
            nb = x + wp
            if cost[nb] == _UNSEEN:
                cost[nb] = nxt
                queue[tail] = nb
                tail += 1
        i = nxt
    for k in range(n):
        if cost[k] == _BLOCKED:
            cost[k] = _UNSEEN
    return tail


def wavefront_padded(blocked_padded: BoolGrid, goal: Cell) -> CostGrid:
    """`wavefront` on a padded blocked grid (see `layout`); returns padded costs (border -1)."""
    hp, wp = blocked_padded.shape
    r, c = check_cell((hp - 2, wp - 2), goal, "goal")
    if blocked_padded[r + 1, c + 1]:
        raise PlanError(f"goal cell {(r, c)} is blocked")
    if hp * wp >= 2**31:
        raise ValueError(f"grid of {hp - 2} x {wp - 2} cells is too large for int32 cell indices")
    blk = np.ascontiguousarray(blocked_padded).reshape(-1)
    cost = np.empty(hp * wp, dtype=np.int32)
    # Each map cell enters the queue at most once.
    queue = np.empty((hp - 2) * (wp - 2), dtype=np.int32)
    _propagate(blk, wp, (r + 1) * wp + (c + 1), cost, queue)
    return cost.reshape(hp, wp)


def wavefront(blocked: BoolGrid, goal: Cell) -> CostGrid:
    """Algorithm 3: int32 steps to `goal` through 4-neighbours over unblocked cells; -1 where unreachable.

    Raises `PlanError` when the goal cell is blocked, ValueError when it is outside the grid.
    """
    return interior(wavefront_padded(padded_blocked(blocked), goal))
