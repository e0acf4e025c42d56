"""Independent, deliberately simple reference implementations the planner tests compare against.

Nothing here shares code with glassbot.planner: plain Python, exact rational geometry.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from fractions import Fraction

import numpy as np
import numpy.typing as npt

Cell = tuple[int, int]


def bfs_costs(blocked: npt.NDArray[np.bool_], goal: Cell) -> npt.NDArray[np.int32]:
    """4-connected breadth-first step counts to `goal`; -1 for blocked and unreachable cells."""
    h, w = blocked.shape
    cost = np.full((h, w), -1, dtype=np.int32)
    cost[goal] = 0
    queue = deque([goal])
    while queue:
        r, c = queue.popleft()
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < h and 0 <= nc < w and not blocked[nr, nc] and cost[nr, nc] < 0:
                cost[nr, nc] = cost[r, c] + 1
                queue.append((nr, nc))
    return cost


def segment_touches_cell(a: Cell, b: Cell, cell: Cell) -> bool:
    """Does the segment between the centres of `a` and `b` meet the closed square of `cell`? (exact)"""
    half = Fraction(1, 2)
    t0, t1 = Fraction(0), Fraction(1)
    for a0, a1, centre in ((a[0], b[0], cell[0]), (a[1], b[1], cell[1])):
        lo, hi = centre - half, centre + half
        d = a1 - a0
        if d == 0:
            if not lo <= a0 <= hi:
                return False
            continue
        ta, tb = Fraction(lo - a0) / d, Fraction(hi - a0) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return False
    return True


def touched_cells(a: Cell, b: Cell) -> set[Cell]:
    """Every cell the segment between the centres of `a` and `b` touches (brute force over its box)."""
    return {
        (r, c)
        for r in range(min(a[0], b[0]) - 1, max(a[0], b[0]) + 2)
        for c in range(min(a[1], b[1]) - 1, max(a[1], b[1]) + 2)
        if segment_touches_cell(a, b, (r, c))
    }


def inflated(blocked: npt.NDArray[np.bool_], radius: float) -> npt.NDArray[np.bool_]:
    """Cells whose centre is within `radius` (≤) of a blocked cell's centre, by brute force."""
    h, w = blocked.shape
    out = np.zeros((h, w), dtype=np.bool_)
    rr, cc = np.nonzero(blocked)
    for r in range(h):
        for c in range(w):
            if rr.size and np.min((rr - r) ** 2 + (cc - c) ** 2) <= radius * radius + 1e-9:
                out[r, c] = True
    return out


def polyline_length(cells: list[Cell]) -> float:
    return sum(math.dist(p, q) for p, q in itertools.pairwise(cells))


def random_grid(seed: int, shape: tuple[int, int], density: float) -> npt.NDArray[np.bool_]:
    return np.random.default_rng(seed).random(shape) < density


def cell_costs(
    blocked: npt.NDArray[np.bool_],
    resolution: float,
    inscribed: float,
    *,
    lethal_margin: float = 0.0,
    k: float = 10.0,
    inflation_radius: float = 0.55,
) -> npt.NDArray[np.int32]:
    """The cost mode's cell costs by brute force: 254 blocked, 253 lethal, 252 exp(-k (d - r)), 0."""
    h, w = blocked.shape
    out = np.zeros((h, w), dtype=np.int32)
    rr, cc = np.nonzero(blocked)
    half_diag = resolution * math.sqrt(2.0) / 2.0
    for r in range(h):
        for c in range(w):
            if blocked[r, c]:
                out[r, c] = 254
                continue
            if rr.size == 0:
                continue
            # The nearest an obstacle may be: to the nearest blocked centre, less half a cell diagonal.
            d = math.sqrt(float(np.min((rr - r) ** 2 + (cc - c) ** 2))) * resolution - half_diag
            if d <= (inscribed + lethal_margin) * (1 + 1e-9):
                out[r, c] = 253
            elif d <= inflation_radius:
                out[r, c] = min(252, round(252 * math.exp(-k * (d - inscribed))))
    return out


# The cost mode's step costs, written out again: (50 + cell cost) x 12 straight, x 17 diagonal.
NEUTRAL, STRAIGHT, DIAGONAL = 50, 12, 17


def least_costs(costs: npt.NDArray[np.integer], goal: Cell) -> npt.NDArray[np.int64]:
    """Textbook Dijkstra (heapq) to `goal` over cell costs, 8-connected without corner cutting through
    cells of cost >= 253; entering a cell of cost c costs (50 + c) x 12 or x 17. -1: none."""
    h, w = costs.shape
    out = np.full((h, w), -1, dtype=np.int64)

    def free(r: int, c: int) -> bool:
        return 0 <= r < h and 0 <= c < w and costs[r, c] < 253

    dist = {goal: 0}
    heap = [(0, goal)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if d > dist[(r, c)]:
            continue
        out[r, c] = d
        # Neighbours step into (r, c): that step costs (r, c)'s weight.
        weight = NEUTRAL + int(costs[r, c])
        for dr, dc in itertools.product((-1, 0, 1), repeat=2):
            if (dr, dc) == (0, 0) or not free(r + dr, c + dc):
                continue
            if dr and dc and not (free(r + dr, c) and free(r, c + dc)):
                continue
            nd = d + (DIAGONAL if dr and dc else STRAIGHT) * weight
            if nd < dist.get((r + dr, c + dc), 1 << 62):
                dist[(r + dr, c + dc)] = nd
                heapq.heappush(heap, (nd, (r + dr, c + dc)))
    return out
