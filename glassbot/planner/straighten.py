"""Cost mode, the last step: drop the waypoints that only the grid's lattice put there.

The grid path steps between cell centres, and pruning keeps a waypoint in every doorway (pinch) and
wherever the line of sight over *cells* breaks. Where a doorway lies askew to the grid (the map frame
is wherever the robot started), no row of cell centres runs down its middle: the waypoints zigzag
through it by up to a cell, the follower drives each leg straight, and the stopping box, which is the
robot's footprint along the leg and its nose at the waypoint, sweeps the jamb that the zigzag turns
towards. In glass_room (seed 1, recorded) the box held the robot 0.4 m short of the room's only door
for 3 s, facing a waypoint 6 cm off the door's middle, and refused the door (glassbot/replanning.py).

So a waypoint is dropped where the straight leg from the waypoint before it to the one after keeps
as clear of the obstacles as the legs it replaces, in continuous distance to where in its cell each
obstacle lies (`glassbot.planner.surfaces`), sampled every `STEP_M`:

- its clearance nowhere falls below theirs, or into the cost band (``planner.inflation_radius_m``)
  where theirs does not: as pruning's shortcuts, it cuts no corner into dearer ground;
- it costs no more to drive: the cost of the clearance (`costs.cost_of`, and the price of the cells
  where a glass screen may go on) plus NavFn's neutral cost, integrated along it.

Legs whose pieces all stay clear of the cost band are left as pruning made them: only near
obstacles can the lattice have put a waypoint where a straight leg would be clearer.

The walk is greedy, as pruning's: from an anchor (first the start) the farthest of the next
`LOOKAHEAD` waypoints that a qualifying leg reaches becomes the next anchor (not the last before the
first failure: through a zigzag the leg over one waypoint may pass nearer a jamb than the one over
two). The goal stays.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot.config import PlannerConfig, RobotConfig
from glassbot.jit import njit
from glassbot.mapper.grid import GridSpec
from glassbot.planner import dijkstra
from glassbot.planner.costs import MAX_COST, cost_of, cost_terms, nearest_obstacle, offsets
from glassbot.planner.inflate import inflate_padded
from glassbot.planner.layout import BoolGrid
from glassbot.planner.surfaces import PANE_RADIUS_M, CellSurfaces

F64 = npt.NDArray[np.float64]

STEP_M = 0.02  # a leg is judged at points this far apart
LOOKAHEAD = 8  # waypoints a leg may reach over: pruning has straightened the rest already


# The map a leg is judged on, for the kernels: (blocked, near, x0, y0, x1, y1, mask, margin, squares,
# continuations, near continuations, resolution, offsets' rows, columns and distances, cost terms).
# `near` (padded) marks the cells within the search's reach of a blocked one, and so for the
# continuations: elsewhere the clearance is the cap, and nothing is searched.
LegMap = tuple[Any, ...]


@njit
def _leg(  # noqa: PLR0917 (a numba kernel)
    ax: float, ay: float, bx: float, by: float, lm: LegMap, least: float, most: float
) -> tuple[float, float]:
    """(least clearance, cost to drive) of the straight leg a-b (grid frame) on the map `lm`,
    judged at points STEP_M or less apart. The cost is NEUTRAL plus the cost of the clearance, or of
    the nearest cell where a screen may go on where that is dearer, times the length. The walk
    stops, with what it has, once the clearance is below `least` or the cost above `most`: the leg
    fails either way."""
    blocked, near, x0, y0, x1, y1, mask, margin, squares, cont, near_cont, res, off_r, off_c, off_d, terms = (
        lm
    )
    lethal_d, inscribed, inflation, scaling = terms
    # A point anywhere in its cell, an obstacle anywhere in its own: a full diagonal, and the margins.
    slack = res * math.sqrt(2.0) + PANE_RADIUS_M + margin
    length = math.hypot(bx - ax, by - ay)
    n = max(1, math.ceil(length / STEP_M))
    worst = inflation
    total = 0.0
    for k in range(n):
        if worst < least or total * length / n > most:
            break
        t = (k + 0.5) / n
        qx = ax + t * (bx - ax)
        qy = ay + t * (by - ay)
        r = math.floor(qy / res)
        c = math.floor(qx / res)
        d = inflation
        if near[r + 1, c + 1]:
            d = nearest_obstacle(
                qx, qy, r, c, blocked, x0, y0, x1, y1, mask, margin, squares, res, off_r, off_c, off_d,
                slack, inflation,
            )  # fmt: skip
            worst = min(worst, d)
        cost = cost_of(d, lethal_d, inscribed, inflation, scaling)
        if near_cont[r + 1, c + 1]:
            dc = nearest_obstacle(
                qx, qy, r, c, cont, x0, y0, x1, y1, mask, 0.0, True, res, off_r, off_c, off_d, slack,
                inflation,
            )  # fmt: skip
            cost = max(cost, min(MAX_COST, cost_of(dc, lethal_d, inscribed, inflation, scaling)))
        total += dijkstra.NEUTRAL + cost
    return worst, total * length / n


@njit
def _straighten(  # noqa: PLR0917 (a numba kernel)
    xs: F64, ys: F64, first: int, lookahead: int, lm: LegMap, keep: npt.NDArray[np.int64]
) -> int:
    """The walk of the module doc over the points (xs, ys) (grid frame; point 0 the start) on the
    map `lm`: the indices of the points kept after it, into `keep`; returns how many."""
    band = lm[15][2]  # the cost band's edge, where clearances stop
    n = xs.shape[0] - 1  # legs of the path as planned
    piece_clear = np.empty(n)
    piece_cost = np.empty(n)
    for i in range(n):
        piece_clear[i], piece_cost[i] = _leg(xs[i], ys[i], xs[i + 1], ys[i + 1], lm, -1.0, np.inf)
    m = 0
    for i in range(1, first + 1):
        keep[m] = i
        m += 1
    anchor = first
    while anchor < n:
        reach = anchor + 1
        worst = piece_clear[anchor]
        spent = piece_cost[anchor]
        for j in range(anchor + 2, min(n, anchor + lookahead) + 1):
            worst = min(worst, piece_clear[j - 1])
            spent += piece_cost[j - 1]
            if worst >= band:
                continue  # clear of the cost band all the way: pruning has judged these legs
            clear, cost = _leg(xs[anchor], ys[anchor], xs[j], ys[j], lm, worst - 1e-9, spent + 1e-9)
            # Not the first failure ends the search: through a zigzag the leg over one waypoint may
            # pass nearer a jamb than the one over two.
            if clear >= worst - 1e-9 and cost <= spent + 1e-9:
                reach = j
        keep[m] = reach
        m += 1
        anchor = reach
    return m


def straighten(
    start: tuple[float, float],
    waypoints: list[tuple[float, float]],
    *,
    first: int,
    blocked: BoolGrid,
    surfaces: CellSurfaces | None,
    grid: GridSpec,
    config: PlannerConfig,
    robot: RobotConfig,
) -> list[int]:
    """Indices of the `waypoints` (after `start`) to keep; those before `first` are kept as they are
    (an escape from a wall, which is where the robot's centre may not be by design)."""
    n = len(waypoints)
    if n - first < 2:
        return list(range(n))
    raw = np.ascontiguousarray(blocked, dtype=np.bool_)
    s = surfaces if surfaces is not None else CellSurfaces.unknown(0)  # squares: no cell's surface read
    # How far the clearance search looks: the cap (the cost band's edge), a point and an obstacle
    # anywhere in their cells (a diagonal), and the margins.
    slack = grid.resolution * math.sqrt(2.0) + PANE_RADIUS_M + s.margin
    reach = config.inflation_radius_m + slack
    off = offsets(math.ceil(reach / grid.resolution) + 1, grid.resolution)
    near = inflate_padded(raw, reach / grid.resolution)
    cont = s.continuations.reshape(raw.shape) & ~raw if s.continuations is not None else None
    if cont is None or not cont.any():
        cont = np.zeros_like(raw)
        near_cont = np.zeros((raw.shape[0] + 2, raw.shape[1] + 2), dtype=np.bool_)
    else:
        near_cont = inflate_padded(cont, reach / grid.resolution)
    ox, oy = grid.origin_x, grid.origin_y
    points = np.array([start, *waypoints], dtype=np.float64)
    keep = np.empty(n, dtype=np.int64)
    lm = (
        raw, near, s.x0 - ox, s.y0 - oy, s.x1 - ox, s.y1 - oy, s.mask, s.margin, surfaces is None, cont,
        near_cont, grid.resolution, *off, cost_terms(config, robot),
    )  # fmt: skip
    m = _straighten(points[:, 0] - ox, points[:, 1] - oy, first, LOOKAHEAD, lm, keep)
    return [int(k) - 1 for k in keep[:m]]


def compile_kernel() -> None:
    """Run the walk once over a tiny map, so that it never compiles inside the daemon's loop."""
    grid = GridSpec(0.15, 8, 8, 0.0, 0.0)
    blocked = np.zeros(grid.shape, dtype=np.bool_)
    blocked[4, 0:3] = True  # a wall beside a zigzag: every leg is judged
    zigzag = [(0.4, 0.4), (0.6, 0.3), (0.8, 0.4), (1.0, 0.3)]
    config, robot = PlannerConfig(), RobotConfig()
    for surfaces in (None, CellSurfaces.unknown(blocked.size)):
        straighten(
            (0.2, 0.3), zigzag, first=0, blocked=blocked, surfaces=surfaces, grid=grid, config=config,
            robot=robot,
        )  # fmt: skip
