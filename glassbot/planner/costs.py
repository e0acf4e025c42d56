"""Cost mode's inflation: a cost per cell from how near an obstacle may be, as Nav2's inflation layer.

A blocked cell says that something is *somewhere* in its square, so the nearest an obstacle may be to
a cell's centre is ``d = (centre distance to the nearest blocked cell's centre) - half a cell diagonal``.
With the robot's inscribed radius r (half its width) the cost of a cell is

- ``BLOCKED`` (254): the cell itself is blocked;
- ``LETHAL`` (253): ``d <= r + planner.lethal_margin_m``: the robot's centre here means contact,
  whatever its heading (Nav2's "inscribed" cost). The planner never enters these cells;
- ``252 exp(-k (d - r))`` out to ``d <= planner.inflation_radius_m``, with
  ``k = planner.cost_scaling_factor``: the nearer the walls, the dearer, so a path keeps away from
  them where it can and runs down the middle of a doorway;
- 0 beyond.

The half cell diagonal is what makes "not lethal" safe: from a centre farther than
``r + diagonal / 2`` from every blocked centre, no point of any blocked square is within r. At 15 cm
cells the lethal radius is 0.19 + 0.106 = 0.297 m of centre distance, just under two cells, so the
lethal region is the 3 x 3 block around each blocked cell and the nearest a non-lethal cell's centre
comes to a blocked square is 1.5 cells (0.225 m, against a half width of 0.19 m). Two cells is also
where a 0.80 m door stops being passable at the worst offset to the grid (its free cells are then
0.60 m, and only the middle two are two cells from both jambs): docs/planner.md has the figure.

The distances are exact Euclidean ones up to the inflation radius: a row pass gives each cell its
squared distance along the row to the nearest blocked cell (capped), a column pass takes the least
``dr² + row_distance²`` over the ±R rows around it (R = the inflation radius in cells, rounded up:
5 for the defaults at 15 cm), and a table turns squared distances into costs. About 2R + 3 passes
of vectorised 16-bit operations per cell.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.typing as npt

from glassbot.config import PlannerConfig, RobotConfig
from glassbot.jit import njit
from glassbot.mapper.mirror import SUB
from glassbot.planner.layout import BoolGrid
from glassbot.planner.surfaces import PANE_RADIUS_M, CellSurfaces

CostMap = npt.NDArray[np.uint8]
F64 = npt.NDArray[np.float64]

BLOCKED = 254
LETHAL = 253  # from here up the planner never enters a cell
MAX_COST = 252  # the dearest cell the planner may enter
_REL_TOL = 1e-9  # "exactly at the radius counts", as inflate.py


def half_diagonal_m(resolution: float) -> float:
    """How much nearer than a blocked cell's centre its contents may be: half the cell diagonal."""
    return resolution * math.sqrt(2.0) / 2.0


def lethal_radius_m(config: PlannerConfig, robot: RobotConfig, resolution: float) -> float:
    """The centre-to-centre distance within which a blocked cell makes a cell lethal."""
    return robot.inscribed_radius_m + config.lethal_margin_m + half_diagonal_m(resolution)


@njit
def cost_of(d: float, lethal_d: float, inscribed: float, inflation: float, scaling: float) -> int:
    """The cost where the nearest obstacle may be `d` metres away: LETHAL within `lethal_d`,
    ``252 exp(-scaling (d - inscribed))`` out to `inflation`, 0 beyond (the module doc)."""
    if d <= lethal_d * (1.0 + _REL_TOL):
        return LETHAL
    if d > inflation:
        return 0
    return min(MAX_COST, math.floor(MAX_COST * math.exp(-scaling * (d - inscribed)) + 0.5))


def cost_terms(config: PlannerConfig, robot: RobotConfig) -> tuple[float, float, float, float]:
    """`cost_of`'s arguments after `d`, from the planner's settings and the robot's footprint."""
    r = robot.inscribed_radius_m
    return r + config.lethal_margin_m, r, config.inflation_radius_m, config.cost_scaling_factor


def cost_at(config: PlannerConfig, robot: RobotConfig, d: float) -> int:
    """The cost of a cell whose nearest obstacle may be `d` metres away (``d`` as in the module doc)."""
    return int(cost_of(d, *cost_terms(config, robot)))


@functools.lru_cache(maxsize=8)
def cost_table(config: PlannerConfig, robot: RobotConfig, resolution: float) -> tuple[CostMap, int]:
    """``(table, R)``: ``table[k]`` is the cost of a cell k cells² (centre to centre) from the nearest
    blocked cell; R is the reach of the costs in whole cells (the row distances are capped at R + 1).
    Cached (configs are frozen): the caller must not write to the table."""
    half_diag = half_diagonal_m(resolution)
    reach_m = max(config.inflation_radius_m, lethal_radius_m(config, robot, resolution) - half_diag)
    big_r = math.ceil((reach_m + half_diag) / resolution)
    table = np.zeros(big_r * big_r + (big_r + 1) ** 2 + 1, dtype=np.uint8)
    lethal_cells = lethal_radius_m(config, robot, resolution) / resolution
    for k in range(table.shape[0]):
        if k == 0:
            table[k] = BLOCKED
        elif k <= lethal_cells * lethal_cells * (1.0 + _REL_TOL):
            table[k] = LETHAL
        else:
            table[k] = min(LETHAL - 1, cost_at(config, robot, math.sqrt(k) * resolution - half_diag))
    table.flags.writeable = False
    return table, big_r


@njit
def _inflation_costs(  # noqa: PLR0917 (a numba kernel: positional arrays)
    raw: npt.NDArray[np.uint8],
    table: CostMap,
    big_r: int,
    row_sq: npt.NDArray[np.uint16],
    acc: npt.NDArray[np.uint16],
    out: CostMap,
) -> None:
    """Costs of the (H, W) blocked grid `raw` into the interior of the padded `out` (H + 2, W + 2).

    In 16 bits: squared distances stay below R² + (R + 1)², so the column pass is a 16-bit add and
    min per row offset, which LLVM vectorises (int32 with a square per cell ran ~3x slower).
    """
    h, w = raw.shape
    far = big_r + 1
    for r in range(h):  # squared distance along the row to the nearest blocked cell, capped at (R + 1)²
        row = raw[r]
        sq = row_sq[r]
        d = far
        for c in range(w):
            if row[c]:
                d = 0
            elif d < far:
                d += 1
            sq[c] = d
        d = far
        for c in range(w - 1, -1, -1):
            if row[c]:
                d = 0
            elif d < far:
                d += 1
            v = min(sq[c], d)
            sq[c] = v * v
    for r in range(h):  # the least dr² + row² over the rows r - R .. r + R
        src = row_sq[r]
        for c in range(w):
            acc[c] = src[c]
        for dr in range(1, big_r + 1):
            dd = np.uint16(dr * dr)
            if r - dr >= 0:
                src = row_sq[r - dr]
                for c in range(w):
                    acc[c] = min(acc[c], np.uint16(dd + src[c]))
            if r + dr < h:
                src = row_sq[r + dr]
                for c in range(w):
                    acc[c] = min(acc[c], np.uint16(dd + src[c]))
        dst = out[r + 1]
        for c in range(w):
            dst[c + 1] = table[acc[c]]


def inflation_costs_padded(blocked: BoolGrid, table: CostMap, big_r: int) -> CostMap:
    """The cell costs of `blocked` (see the module doc), in the padded layout with a BLOCKED border."""
    raw = np.ascontiguousarray(blocked, dtype=np.bool_)
    if raw.ndim != 2:
        raise ValueError(f"a grid must be 2-D, got shape {raw.shape}")
    if big_r > 150:
        raise ValueError(f"the inflation reaches {big_r} cells; at most 150 are supported")
    h, w = raw.shape
    out = np.empty((h + 2, w + 2), dtype=np.uint8)
    out[[0, -1], :] = BLOCKED
    out[:, [0, -1]] = BLOCKED
    row_sq = np.empty((h, w), dtype=np.uint16)
    acc = np.empty(w, dtype=np.uint16)
    _inflation_costs(raw.view(np.uint8), table, big_r, row_sq, acc, out)
    return out


def inflation_costs(
    blocked: BoolGrid, config: PlannerConfig, robot: RobotConfig, resolution: float
) -> CostMap:
    """The ``(H, W)`` uint8 cell costs of a blocked grid (BLOCKED, LETHAL, 252 .. 0)."""
    table, big_r = cost_table(config, robot, resolution)
    return inflation_costs_padded(blocked, table, big_r)[1:-1, 1:-1]


@njit
def _segment_distance(px: float, py: float, x0: float, y0: float, x1: float, y1: float) -> float:  # noqa: PLR0917 (a numba helper)
    dx = x1 - x0
    dy = y1 - y0
    dd = dx * dx + dy * dy
    t = 0.0 if dd <= 0.0 else max(0.0, min(1.0, ((px - x0) * dx + (py - y0) * dy) / dd))
    return math.hypot(px - x0 - t * dx, py - y0 - t * dy)


@njit
def _box_distance(px: float, py: float, x0: float, y0: float, size: float) -> float:
    """From (px, py) to the square [x0, x0 + size] × [y0, y0 + size] (0 inside)."""
    dx = max(x0 - px, 0.0, px - x0 - size)
    dy = max(y0 - py, 0.0, py - y0 - size)
    return math.hypot(dx, dy)


@njit
def _cell_distance(  # noqa: PLR0917 (a numba helper)
    qx: float,
    qy: float,
    k: int,
    bx: float,
    by: float,
    x0: npt.NDArray[np.float64],
    y0: npt.NDArray[np.float64],
    x1: npt.NDArray[np.float64],
    y1: npt.NDArray[np.float64],
    mask: npt.NDArray[np.uint16],
    margin: float,
    pane_radius: float,
    sub: int,
    resolution: float,
) -> float:
    """From (qx, qy) to the obstacle of blocked cell k, whose square starts at (bx, by): its pane
    piece, its echoes' sub-squares, or its square, less the margins."""
    if not math.isnan(x0[k]):
        return _segment_distance(qx, qy, x0[k], y0[k], x1[k], y1[k]) - pane_radius - margin
    m = int(mask[k])
    if m == 0:
        return _box_distance(qx, qy, bx, by, resolution)
    size = resolution / sub
    best = np.inf
    for bit in range(sub * sub):
        if m >> bit & 1:
            sy = bit // sub
            sx = bit - sy * sub
            best = min(best, _box_distance(qx, qy, bx + sx * size, by + sy * size, size))
    return best - margin


@njit
def _surface_costs(  # noqa: PLR0917 (a numba kernel: positional arrays)
    raw: npt.NDArray[np.bool_],
    x0: npt.NDArray[np.float64],
    y0: npt.NDArray[np.float64],
    x1: npt.NDArray[np.float64],
    y1: npt.NDArray[np.float64],
    mask: npt.NDArray[np.uint16],
    margin: float,
    pane_radius: float,
    sub: int,
    resolution: float,
    off_r: npt.NDArray[np.int64],
    off_c: npt.NDArray[np.int64],
    off_d: npt.NDArray[np.float64],
    lethal_d: float,
    inscribed: float,
    inflation: float,
    scaling: float,
    squares: CostMap,
    out: CostMap,
) -> None:
    """The costs on squares (`squares`, padded) where those call a cell free to enter; where they
    call it lethal, the cost from each blocked cell's obstacle where its surface says (grid frame:
    the origin at 0, 0). Only there can knowing where in its cell an obstacle lies change what the
    robot may do; elsewhere a cost on squares is a little dearer than the exact one, never cheaper.
    The blocked cells round a cell are visited nearest first (`off_*`, sorted by centre distance)
    until none can be nearer than the nearest found: half a diagonal and the margins nearer than
    its centre."""
    h, w = raw.shape
    slack = resolution * math.sqrt(2.0) / 2.0 + pane_radius + margin
    for r in range(h):
        dst = out[r + 1]
        for c in range(w):
            if raw[r, c]:
                dst[c + 1] = BLOCKED
                continue
            if squares[r + 1, c + 1] < LETHAL:
                dst[c + 1] = squares[r + 1, c + 1]
                continue
            qx = (c + 0.5) * resolution
            qy = (r + 0.5) * resolution
            best = np.inf
            for i in range(off_d.shape[0]):
                if off_d[i] - slack >= best:
                    break
                rr = r + off_r[i]
                cc = c + off_c[i]
                if rr < 0 or rr >= h or cc < 0 or cc >= w or not raw[rr, cc]:
                    continue
                d = _cell_distance(
                    qx, qy, rr * w + cc, cc * resolution, rr * resolution, x0, y0, x1, y1, mask, margin,
                    pane_radius, sub, resolution,
                )  # fmt: skip
                best = min(best, d)
            dst[c + 1] = cost_of(best, lethal_d, inscribed, inflation, scaling)


@functools.lru_cache(maxsize=8)
def _offsets(big_r: int, resolution: float) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], F64]:
    """The cell offsets within `big_r`, nearest first, and their centre distances (m)."""
    dr, dc = np.mgrid[-big_r : big_r + 1, -big_r : big_r + 1]
    d = np.hypot(dr, dc).ravel() * resolution
    order = np.argsort(d, kind="stable")
    out = (dr.ravel()[order].astype(np.int64), dc.ravel()[order].astype(np.int64), d[order])
    for a in out:
        a.flags.writeable = False
    return out


def surface_costs_padded(
    blocked: BoolGrid,
    surfaces: CellSurfaces,
    origin: tuple[float, float],
    *,
    config: PlannerConfig,
    robot: RobotConfig,
    resolution: float,
) -> CostMap:
    """The cell costs of `blocked` with each blocked cell's obstacle where its surface says (see
    `glassbot.planner.surfaces`), in the padded layout with a BLOCKED border. Pane pieces are in
    world metres; `origin` is the grid's."""
    raw = np.ascontiguousarray(blocked, dtype=np.bool_)
    if raw.ndim != 2:
        raise ValueError(f"a grid must be 2-D, got shape {raw.shape}")
    h, w = raw.shape
    if surfaces.x0.shape[0] != h * w:
        raise ValueError(f"surfaces hold {surfaces.x0.shape[0]} cells, the grid {h * w}")
    table, big_r = cost_table(config, robot, resolution)
    squares = inflation_costs_padded(raw, table, big_r)
    out = np.empty((h + 2, w + 2), dtype=np.uint8)
    out[[0, -1], :] = BLOCKED
    out[:, [0, -1]] = BLOCKED
    ox, oy = origin
    off_r, off_c, off_d = _offsets(big_r, resolution)
    _surface_costs(
        raw, surfaces.x0 - ox, surfaces.y0 - oy, surfaces.x1 - ox, surfaces.y1 - oy, surfaces.mask,
        surfaces.margin, PANE_RADIUS_M, SUB, resolution, off_r, off_c, off_d,
        *cost_terms(config, robot), squares, out,
    )  # fmt: skip
    if surfaces.continuations is not None:
        _price_continuations(out, surfaces.continuations.reshape(h, w) & ~raw, table, big_r)
    return out


def _price_continuations(out: CostMap, cells: BoolGrid, table: CostMap, big_r: int) -> None:
    """Where a glass screen may go on unseen (`CellSurfaces.continuations`), the costs an obstacle
    there would give, at most MAX_COST: never lethal, so a goal beyond is reached through them when
    nothing else leads on, but a door beside them is driven through its middle (padded, in place)."""
    if not cells.any():
        return
    priced = np.minimum(inflation_costs_padded(cells, table, big_r), MAX_COST)
    free = out < LETHAL
    out[free] = np.maximum(out[free], priced[free])
