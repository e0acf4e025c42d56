"""Inflation: grow every blocked cell by the robot's radius, so the planner can treat the robot as a point.

A cell is inflated when its centre lies within ``radius`` of the centre of a blocked cell, in
Euclidean distance: the blocked region grows by a disk, not a square. A cell at exactly ``radius``
counts as inside (a relative tolerance of 1e-9 absorbs the rounding of ``metres / resolution``). The
radius is the robot's (``planner.robot_radius_m``, 0.26 m for the P3-DX) plus ``planner.margin_m``.

Centre-to-centre distance is the usual grid convention, but a blocked cell only says that something
is *somewhere* in it: the true surface may be up to half a cell diagonal (0.106 m at 15 cm cells)
nearer than the cell centre. ``margin_m`` is where to buy that back when it matters.

The kernel stamps the disk only around the *boundary* blocked cells (those with a 4-neighbour that
is not blocked): the nearest blocked cell to any free cell is always such a cell (a blocked cell whose
four neighbours are blocked has a neighbour nearer to every outside cell), so the result is exact,
and the work is proportional to the length of the obstacle outlines, not their area. The disk is
stored as one half-width per row offset, so each stamp is a few contiguous row writes.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from glassbot.config import PlannerConfig
from glassbot.jit import njit
from glassbot.planner.layout import BoolGrid, interior

# "Exactly r counts": d² ≤ r² (1 + ε) keeps 0.45 m / 0.15 m = 3.0000000000000004 honest both ways.
_REL_TOL = 1e-9


def inflation_radius_cells(config: PlannerConfig, resolution: float) -> float:
    """Robot radius plus margin, in cells of `resolution` metres."""
    return (config.robot_radius_m + config.margin_m) / resolution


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
def _stamp_boundaries(raw: BoolGrid, hw: npt.NDArray[np.int32], out: BoolGrid) -> int:
    """Stamp the disk around every boundary cell of `raw` into the padded `out`; returns the stamp count.

    `out` already holds `raw` in its interior; out[r + 1, c + 1] is cell (r, c).
    """
    h, w = raw.shape
    big_r = (hw.shape[0] - 1) // 2
    stamps = 0
    for r in range(h):
        for c in range(w):
            if not raw[r, c]:
                continue
            # A blocked cell whose in-grid 4-neighbours are all blocked is nobody's nearest.
            if (
                (r == 0 or raw[r - 1, c])
                and (r == h - 1 or raw[r + 1, c])
                and (c == 0 or raw[r, c - 1])
                and (c == w - 1 or raw[r, c + 1])
            ):
                continue
            stamps += 1
            for k in range(hw.shape[0]):
                rr = r + k - big_r
                if rr < 0 or rr >= h:
                    continue
                lo = max(c - hw[k], 0)
                hi = min(c + hw[k], w - 1)
                row = out[rr + 1]
                for cc in range(lo + 1, hi + 2):
                    row[cc] = True
    return stamps


def inflate_padded(blocked: BoolGrid, radius_cells: float) -> BoolGrid:
    """`inflate`, returned in the padded layout (``(H + 2, W + 2)``, blocked border)."""
    raw = np.ascontiguousarray(blocked, dtype=np.bool_)
    if raw.ndim != 2:
        raise ValueError(f"a grid must be 2-D, got shape {raw.shape}")
    hw = disk_half_widths(radius_cells)
    out = np.ones((raw.shape[0] + 2, raw.shape[1] + 2), dtype=np.bool_)
    out[1:-1, 1:-1] = raw
    if hw.shape[0] > 1 or hw[0] > 0:
        _stamp_boundaries(raw, hw, out)
    return out


def inflate(blocked: BoolGrid, radius_cells: float) -> BoolGrid:
    """The cells within `radius_cells` (Euclidean, centre to centre) of a blocked cell, blocked included.

    Use `inflation_radius_cells(config, resolution)` for the robot's radius plus margin.
    """
    return interior(inflate_padded(blocked, radius_cells))
