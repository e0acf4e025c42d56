"""Inflation: grow every blocked cell by the robot's radius, so the planner can treat the robot as a point.

A cell is inflated when its centre lies within ``radius`` of the centre of a blocked cell, in
Euclidean distance: the blocked region grows by a disk, not a square. A cell at exactly ``radius``
counts as inside (a relative tolerance of 1e-9 absorbs the rounding of ``metres / resolution``). In
the paper mode the radius is the robot's circumscribed radius (``robot:``, 0.31 m for the P3-DX's
footprint) plus ``planner.margin_m``; the cost mode grows its lethal region with the same disk.

Centre-to-centre distance is the usual grid convention, but a blocked cell only says that something
is *somewhere* in it: the true surface may be up to half a cell diagonal (0.106 m at 15 cm cells)
nearer than the cell centre. ``margin_m`` is where to buy that back when it matters.

The disk is stored as one half-width per row offset: ``(dr, dc)`` is in it when ``|dc| <= hw[dr]``.
So the dilation by the disk is the OR, over the 2R + 1 row offsets dr, of the input rows r + dr each
dilated along the row by hw[dr], and a row dilation by k is the one by k - 1 OR the row shifted by
±k. The kernel streams the rows through a small ring buffer: about 3R + 1 vectorised byte ORs per
cell, independent of how much of the map is blocked (measured: ~0.3 ms for 1000 × 1000 at the
P3-DX's 2.07 cells, against ~1.8 ms for stamping the disk around every boundary cell).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from glassbot.config import PlannerConfig, RobotConfig
from glassbot.jit import njit
from glassbot.planner.layout import BoolGrid, interior

# "Exactly r counts": d² ≤ r² (1 + ε) keeps 0.45 m / 0.15 m = 3.0000000000000004 honest both ways.
_REL_TOL = 1e-9


def inflation_radius_m(config: PlannerConfig, robot: RobotConfig) -> float:
    """The paper mode's inflation: the robot's circumscribed radius plus ``planner.margin_m``."""
    return robot.circumscribed_radius_m + config.margin_m


def inflation_radius_cells(config: PlannerConfig, robot: RobotConfig, resolution: float) -> float:
    """`inflation_radius_m` in cells of `resolution` metres."""
    return inflation_radius_m(config, robot) / resolution


def disk_half_widths(radius_cells: float) -> npt.NDArray[np.int32]:
    """``hw[k]`` for row offsets ``dr = k - R``: the disk holds ``(dr, dc)`` for ``|dc| <= hw[k]``."""
    if not radius_cells >= 0 or not math.isfinite(radius_cells):
        raise ValueError(f"inflation radius must be finite and >= 0 cells, got {radius_cells}")
    limit = radius_cells * radius_cells * (1.0 + _REL_TOL)
    big_r = math.isqrt(math.floor(limit))
    hw = np.empty(2 * big_r + 1, dtype=np.int32)
    for dr in range(-big_r, big_r + 1):
        hw[dr + big_r] = math.isqrt(math.floor(limit - dr * dr))
    return hw


def disk_offsets(radius_cells: float) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int32]]:
    """All ``(dr, dc)`` of the disk, as two arrays (for checks around a few cells)."""
    hw = disk_half_widths(radius_cells)
    big_r = (hw.shape[0] - 1) // 2
    drs: list[int] = []
    dcs: list[int] = []
    for k in range(hw.shape[0]):
        for dc in range(-int(hw[k]), int(hw[k]) + 1):
            drs.append(k - big_r)
            dcs.append(dc)
    return np.array(drs, dtype=np.int32), np.array(dcs, dtype=np.int32)


@njit
def _dilate(
    raw: npt.NDArray[np.uint8],
    hw: npt.NDArray[np.int32],
    ring: npt.NDArray[np.uint8],
    out: npt.NDArray[np.uint8],
) -> None:
    """Disk dilation of `raw` (H, W) into the interior of the padded `out` (H + 2, W + 2).

    ``ring[s, k]`` holds the row dilation by half-width k of one recent input row; row r lives in
    slot r mod (2R + 1), so the 2R + 1 rows an output row needs are always there, and all of it
    stays in L1. Every inner loop is a byte copy or OR over whole rows indexed by the loop counter
    itself (whole-row views, no offset slices: numba then proves the indices non-negative and
    the layout contiguous, and LLVM vectorises; with offset slices this ran 6x slower).
    """
    h, w = raw.shape
    big_r = (hw.shape[0] - 1) // 2
    slots = 2 * big_r + 1
    kmax = ring.shape[1] - 1
    for t in range(h + big_r):
        if t < h:  # the row dilations of input row t, by 0 .. kmax
            slot = ring[t % slots]
            row = raw[t]
            h0 = slot[0]
            for c in range(w):
                h0[c] = row[c]
            for k in range(1, kmax + 1):
                hk = slot[k]
                prev = slot[k - 1]
                for c in range(w):
                    hk[c] = prev[c]
                for c in range(w - k):
                    hk[c + k] |= row[c]
                for c in range(w - k):
                    hk[c] |= row[c + k]
        r = t - big_r  # output row r needs input rows r - R .. r + R, all in the ring by now
        if r >= 0:
            dst = out[r + 1]
            for c in range(w):
                dst[c + 1] = 0
            for dr in range(-big_r, big_r + 1):
                rr = r + dr
                if 0 <= rr < h:
                    src = ring[rr % slots, hw[dr + big_r]]
                    for c in range(w):
                        dst[c + 1] |= src[c]


def inflate_padded(blocked: BoolGrid, radius_cells: float) -> BoolGrid:
    """`inflate`, returned in the padded layout (``(H + 2, W + 2)``, blocked border)."""
    raw = np.ascontiguousarray(blocked, dtype=np.bool_)
    if raw.ndim != 2:
        raise ValueError(f"a grid must be 2-D, got shape {raw.shape}")
    hw = disk_half_widths(radius_cells)
    h, w = raw.shape
    out = np.empty((h + 2, w + 2), dtype=np.uint8)
    out[[0, -1], :] = 1
    out[:, [0, -1]] = 1
    ring = np.empty((hw.shape[0], int(hw.max()) + 1, w), dtype=np.uint8)
    _dilate(raw.view(np.uint8), hw, ring, out)
    return out.view(np.bool_)


def inflate(blocked: BoolGrid, radius_cells: float) -> BoolGrid:
    """The cells within `radius_cells` (Euclidean, centre to centre) of a blocked cell, blocked included.

    Use `inflation_radius_cells(config, resolution)` for the robot's radius plus margin.
    """
    return interior(inflate_padded(blocked, radius_cells))
