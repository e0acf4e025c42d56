"""From a scan to cells: the sensor pose, Equation 1, and the rasterisation of Figure 9.

Cells inside the kernels are flat indices ``row * width + col`` (``-1``: no cell); the Python side
speaks ``(row, col)``. The kernels here are shared by both mappers.

Rasterisation (Figure 9, "raster conversion" of the segment cell_R(t) → cell_{n-1}(t)): we use the
*supercover* of the segment between the two cell centres — every cell the segment passes through,
4-connected, one cell per crossed row or column boundary. Algorithm 2 walks this list looking for a
cell that already holds evidence (SDC > 0), i.e. the glass pane the beam went through. A Bresenham
line is 8-connected: where a pane is rasterised diagonally (its cells touching only at corners) a
Bresenham ray can step diagonally between two of its cells and never see the pane; a 4-connected
ray cannot cross an 8-connected surface without entering one of its cells. The price is about √2 more
cells on diagonal rays. Bresenham is kept behind ``MapperConfig.raster`` so the eval can show the
difference. On an exact corner crossing the supercover steps along x (columns) first.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from glassbot.config import MapperConfig, Mount
from glassbot.jit import njit
from glassbot.mapper.grid import Cell, GridSpec
from glassbot.types import LaserScan, Pose2D

IntArray = npt.NDArray[np.int64]


def sensor_pose(robot: Pose2D, mount: Mount) -> Pose2D:
    """The laser's pose in the map frame: robot ⊕ mount (the mount is given in the robot frame)."""
    return robot.compose(Pose2D(mount.x, mount.y, mount.theta))


def grid_around(config: MapperConfig, x: float, y: float) -> GridSpec:
    """The configured extent (50 m × 50 m by default) at the configured resolution, centred on (x, y)."""
    return GridSpec.around(x, y, config.width_m, config.height_m, config.resolution_m)


@njit
def beam_cells(  # noqa: PLR0917 (a numba kernel)
    ranges: npt.NDArray[np.float32],
    angle_min: float,
    angle_increment: float,
    sx: float,
    sy: float,
    stheta: float,
    d_min: float,
    d_max: float,
    origin_x: float,
    origin_y: float,
    resolution: float,
    width: int,
    height: int,
    out: IntArray,
) -> tuple[int, int]:
    """Alg. 1 lines 2-5 for every beam: cell_n(t) = f(d_n, θ_n, P_R, θ_R) by Equation 1, or -1.

    Equation 1 with the sensor pose (sx, sy, stheta) in place of the robot's: the beam starts at the
    laser, not at the centre of rotation. Beam angles are in the robot frame (LaserScan contract).
    A range outside [d_min, d_max] (0 = no echo; NaN fails both tests) gives -1, and so does an
    endpoint outside the grid. Returns (beams out of range, beams ending outside the grid).
    """
    n_invalid = 0
    n_outside = 0
    for i in range(ranges.shape[0]):
        d = ranges[i]
        if d >= d_min and d <= d_max:  # Alg.1 l.2
            a = stheta + angle_min + i * angle_increment
            x = sx + d * math.cos(a)  # Eq. 1
            y = sy + d * math.sin(a)
            col = math.floor((x - origin_x) / resolution)
            row = math.floor((y - origin_y) / resolution)
            if 0 <= row < height and 0 <= col < width:
                out[i] = row * width + col  # Alg.1 l.3
            else:
                out[i] = -1  # outside the map: counted and ignored
                n_outside += 1
        else:
            out[i] = -1  # Alg.1 l.5
            n_invalid += 1
    return n_invalid, n_outside


@njit
def _put(row: int, col: int, width: int, height: int, out: IntArray, k: int) -> None:  # noqa: PLR0917 (a numba kernel)
    if 0 <= row < height and 0 <= col < width:
        out[k] = row * width + col
    else:
        out[k] = -1


@njit
def supercover(  # noqa: PLR0917 (a numba kernel)
    r0: int, c0: int, r1: int, c1: int, width: int, height: int, out: IntArray, corners: bool = False
) -> int:
    """Cells crossed by the segment between the centres of (r0, c0) and (r1, c1), in order.

    Writes flat indices (-1 for a cell off the grid) into `out` and returns how many: out[0] is
    (r0, c0), out[count - 1] is (r1, c1). Where the segment passes exactly through a grid corner it
    steps along the columns first; with `corners` it also lists the other cell beside that corner (the
    planner's line of sight: a shortcut never cuts a corner). `out` holds at least |dr| + |dc| + 1
    cells, min(|dr|, |dc|) more with `corners` (`supercover_size`).
    """
    nr = abs(r1 - r0)
    nc = abs(c1 - c0)
    sr = 1 if r1 > r0 else -1
    sc = 1 if c1 > c0 else -1
    r = r0
    c = c0
    _put(r, c, width, height, out, 0)
    k = 1
    ir = 0
    ic = 0
    while ir < nr or ic < nc:
        # The segment crosses its next column boundary at t = (ic + 1/2) / nc and its next row boundary
        # at t = (ir + 1/2) / nr; take the earlier (columns on a tie), in integers.
        d = (1 + 2 * ic) * nr - (1 + 2 * ir) * nc
        if d <= 0:
            c += sc
            ic += 1
        else:
            r += sr
            ir += 1
        _put(r, c, width, height, out, k)
        k += 1
        if d == 0 and corners:  # the row boundary at the same point: the next step is the row's
            _put(r + sr, c - sc, width, height, out, k)
            k += 1
    return k


@njit
def supercover_size(r0: int, c0: int, r1: int, c1: int, corners: bool = False) -> int:
    """The length of `out` that `supercover` needs for this segment."""
    nr, nc = abs(r1 - r0), abs(c1 - c0)
    return nr + nc + 1 + (min(nr, nc) if corners else 0)


def supercover_cells(a: Cell, b: Cell, corners: bool = False) -> list[Cell]:
    """`supercover` from cell `a` to cell `b` as a list of (row, col), on no particular grid."""
    r0, c0, r1, c1 = int(a[0]), int(a[1]), int(b[0]), int(b[1])
    # The segment stays inside the two cells' bounding box: walk on that box as the grid.
    top, left = min(r0, r1), min(c0, c1)
    w, h = abs(c1 - c0) + 1, abs(r1 - r0) + 1
    out = np.empty(supercover_size(r0, c0, r1, c1, corners), dtype=np.int64)
    n = supercover(r0 - top, c0 - left, r1 - top, c1 - left, w, h, out, corners)
    return [(top + int(v) // w, left + int(v) % w) for v in out[:n]]


@njit
def bresenham(r0: int, c0: int, r1: int, c1: int, width: int, height: int, out: IntArray) -> int:  # noqa: PLR0917 (a numba kernel)
    """The 8-connected Bresenham line from (r0, c0) to (r1, c1); same contract as `supercover`."""
    dc = abs(c1 - c0)
    dr = -abs(r1 - r0)
    sc = 1 if c1 > c0 else -1
    sr = 1 if r1 > r0 else -1
    err = dc + dr
    r = r0
    c = c0
    k = 0
    while True:
        _put(r, c, width, height, out, k)
        k += 1
        if r == r1 and c == c1:
            return k
        e2 = 2 * err
        if e2 >= dr:
            err += dr
            c += sc
        if e2 <= dc:
            err += dc
            r += sr


@njit
def raster(  # noqa: PLR0917 (a numba kernel)
    r0: int, c0: int, r1: int, c1: int, width: int, height: int, out: IntArray, use_supercover: bool
) -> int:
    """Figure 9: the list L of cells from (r0, c0) to (r1, c1), by the configured rasterisation."""
    if use_supercover:
        return supercover(r0, c0, r1, c1, width, height, out)
    return bresenham(r0, c0, r1, c1, width, height, out)


@njit
def mark_seen(  # noqa: PLR0917 (a numba kernel)
    cells: IntArray,
    r_row: int,
    r_col: int,
    width: int,
    height: int,
    seen: npt.NDArray[np.bool_],
    line: IntArray,
    use_supercover: bool,
) -> None:
    """Mark as observed every cell on the line from the sensor to each beam's cell, that cell included.

    Only beams with a cell count (no echo proves nothing: the beam may have gone through glass).
    Consecutive beams ending in the same cell draw the same line, so each run is drawn once.
    """
    last = -1
    for i in range(cells.shape[0]):
        c = cells[i]
        if c < 0 or c == last:
            continue
        last = c
        k = raster(r_row, r_col, c // width, c % width, width, height, line, use_supercover)
        for j in range(k):
            if line[j] >= 0:
                seen[line[j]] = True


@njit
def mark_passed(  # noqa: PLR0917 (a numba kernel)
    sx: float,
    sy: float,
    dirx: npt.NDArray[np.float64],
    diry: npt.NDArray[np.float64],
    ranges: npt.NDArray[np.float64],
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
    skip: int,
    scan: int,
    line: IntArray,
    last_scan: npt.NDArray[np.int32],
    passed: npt.NDArray[np.int32],
) -> None:
    """Count in `passed` the scans (numbered `scan`) whose beams went through a cell: the cells of
    the `bresenham` line from the sensor's cell to each echo's (`ranges` 0: none), less the echo's
    cell and the `skip` before it (an echo near a cell's edge falls in the next one). An echo beyond
    the grid's edge (a door, a window) still passes the cells inside it: `line` has room for the
    longest beam (`line_buffer`'s `reach_m`); a longer one is left out."""
    r0 = math.floor((sy - origin_y) / res)
    c0 = math.floor((sx - origin_x) / res)
    for i in range(ranges.shape[0]):
        d = ranges[i]
        if d <= 0.0:
            continue
        r1 = math.floor((sy + d * diry[i] - origin_y) / res)
        c1 = math.floor((sx + d * dirx[i] - origin_x) / res)
        if max(abs(r1 - r0), abs(c1 - c0)) >= line.shape[0]:
            continue
        k = bresenham(r0, c0, r1, c1, width, height, line)
        for j in range(k - 1 - skip):
            e = line[j]
            if e >= 0 and last_scan[e] != scan:
                last_scan[e] = scan
                passed[e] += 1


def line_buffer(spec: GridSpec, reach_m: float = 0.0) -> IntArray:
    """Room for the longest line on this grid (corner to corner, supercover), or from a cell of it
    `reach_m` long (out past its edge, Bresenham)."""
    return np.empty(
        max(spec.width + spec.height + 1, math.ceil(reach_m / spec.resolution) + 2), dtype=np.int64
    )


def scan_cells(
    ranges: npt.NDArray[np.float32],
    scan: LaserScan,
    sensor: Pose2D,
    d_min: float,
    d_max: float,
    *,
    spec: GridSpec,
    out: IntArray,
) -> tuple[int, int]:
    """`beam_cells` for one scan from the laser's pose, keeping ranges in [d_min, d_max]:
    (beams out of range, beams off the grid)."""
    return beam_cells(
        ranges,
        float(scan.angle_min),
        float(scan.angle_increment),
        float(sensor.x),
        float(sensor.y),
        float(sensor.theta),
        float(d_min),
        float(d_max),
        float(spec.origin_x),
        float(spec.origin_y),
        float(spec.resolution),
        spec.width,
        spec.height,
        out,
    )
