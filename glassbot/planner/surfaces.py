"""Where in its cell an obstacle lies, for the cost mode and the safety box.

A blocked cell says only that something is somewhere in its square, so the cost mode assumes it at
the square's corner nearest each cell (costs.py, half a cell diagonal). Square to the grid that still
passes a 0.80 m door; at an angle to it, not at every offset (docs/planner.md, "Not at every angle to
the grid"). The map knows more than the square:

- **echoes**: the glass-aware mapper marks, per cell, which of its `SUB` × `SUB` sub-squares
  (3.75 cm at 15 cm cells) its direct echoes fell in (`mirror.sub_bit`). The obstacle is those
  sub-squares: every echo that made the cell an obstacle set one, so none of it lies elsewhere in
  the cell (noise widens a wall by a sub-square or so). The caller leaves out the cells whose
  echoes may go on unseen beyond where they fell (specular ones, close-range ones:
  `MapPipeline.surfaces`);
- **panes**: a pane the glass-aware mapper found is its segment (`GlassAwareMapper.panes`), known to
  `PANE_RADIUS_M` across.

Both are widened by `planner.surface_margin_m` for the pose's and the tracking's errors. A cell
blocked without either (the paper's SDC alone, a saved map without the layers, a corner of two panes)
keeps its square.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from glassbot.mapper.glass_aware import Segment
from glassbot.mapper.grid import GridSpec
from glassbot.mapper.mirror import SUB

F64 = npt.NDArray[np.float64]
U16 = npt.NDArray[np.uint16]

# A found pane is known to about this across: the line's fit and the glass's thickness.
PANE_RADIUS_M = 0.02


@dataclass(frozen=True, slots=True)
class CellSurfaces:
    """Per flat cell (``row * width + col``): a pane piece from (x0, y0) to (x1, y1) in metres (NaN in
    x0: none), or the `mask` of its sub-squares that hold echoes (0: none, the square); every
    obstacle widened by `margin` (m). `continuations`: the free cells where a found glass screen may
    go on unseen past a door in it (`GlassAwareMapper.continuations`), which the cost mode prices
    like obstacles but lets the robot enter (planner/costs.py); None: none."""

    x0: F64
    y0: F64
    x1: F64
    y1: F64
    mask: U16
    margin: float
    continuations: npt.NDArray[np.bool_] | None = None

    @classmethod
    def unknown(cls, size: int, margin: float = 0.0) -> CellSurfaces:
        nan = np.full(size, np.nan)
        return cls(nan, nan.copy(), nan.copy(), nan.copy(), np.zeros(size, np.uint16), margin)

    @property
    def known(self) -> npt.NDArray[np.bool_]:
        """The cells whose obstacle is located within them (a pane piece or echoes' sub-squares)."""
        known: npt.NDArray[np.bool_] = ~np.isnan(self.x0) | (self.mask != 0)
        return known

    def without_location(self, cells: npt.NDArray[np.int64]) -> CellSurfaces:
        """A copy in which `cells` (flat indices) keep their whole squares: where in them their
        obstacles lie is no longer known."""
        x0, mask = self.x0.copy(), self.mask.copy()
        x0[cells] = np.nan
        mask[cells] = 0
        return CellSurfaces(x0, self.y0, self.x1, self.y1, mask, self.margin, self.continuations)

    def sub_squares(self, spec: GridSpec, cell: int) -> list[tuple[float, float, float, float]]:
        """The cell's sub-squares that hold echoes: (x_min, y_min, x_max, y_max) in metres."""
        return sub_squares_of(spec, cell, int(self.mask[cell]))


# Every sub-square of a cell: the mask of an obstacle that may lie anywhere in its square.
WHOLE_SQUARE = (1 << (SUB * SUB)) - 1


def sub_squares_of(spec: GridSpec, cell: int, mask: int) -> list[tuple[float, float, float, float]]:
    """The sub-squares of `cell` (flat index) set in `mask`: (x_min, y_min, x_max, y_max) in metres."""
    size = spec.resolution / SUB
    row, col = divmod(int(cell), spec.width)
    x0 = spec.origin_x + col * spec.resolution
    y0 = spec.origin_y + row * spec.resolution
    out = []
    for bit in range(SUB * SUB):
        if mask >> bit & 1:
            sy, sx = divmod(bit, SUB)
            out.append((x0 + sx * size, y0 + sy * size, x0 + (sx + 1) * size, y0 + (sy + 1) * size))
    return out


def build(
    spec: GridSpec,
    masks: U16,
    pane_cells: npt.NDArray[np.int64],
    *,
    panes: Sequence[Segment],
    margin_m: float,
    continuations: npt.NDArray[np.bool_] | None = None,
) -> CellSurfaces:
    """Surfaces from the echoes' sub-squares (`masks`, per flat cell) and, for `pane_cells` (flat
    indices), the `panes`' segments; a pane cell's piece replaces its echoes' mask. `continuations`
    (per cell, any shape) as `CellSurfaces`."""
    size = spec.width * spec.height
    masks = np.asarray(masks, dtype=np.uint16).reshape(-1)
    if masks.shape[0] != size:
        raise ValueError(f"masks hold {masks.shape[0]} cells, the grid {size}")
    out = CellSurfaces.unknown(size, margin_m)
    if continuations is not None and continuations.any():
        out = dataclasses.replace(out, continuations=continuations.reshape(-1))
    out.mask[:] = masks
    cells = np.asarray(pane_cells, dtype=np.int64)
    if cells.size:
        out.mask[cells] = 0  # a pane cell is its pane (where it has a piece) or its square
        if panes:
            x0, y0, x1, y1 = pane_pieces(spec, cells, panes)
            ok = ~np.isnan(x0)
            i = cells[ok]
            out.x0[i], out.y0[i], out.x1[i], out.y1[i] = x0[ok], y0[ok], x1[ok], y1[ok]
    return out


def pane_pieces(
    spec: GridSpec, cells: npt.NDArray[np.int64], panes: Sequence[Segment]
) -> tuple[F64, F64, F64, F64]:
    """Per cell, the piece of the one pane that passes within half a cell of its square (a pane cell
    is rasterised between its segment's end cells, so the segment may pass just beside it); NaN where
    none does, or two do (a corner of two panes keeps its square)."""
    res = spec.resolution
    lo_x, lo_y = _corners(spec, cells)
    n = cells.shape[0]
    out = [np.full(n, np.nan) for _ in range(4)]
    found = np.zeros(n, dtype=np.int64)
    for (ax, ay), (bx, by) in panes:
        length = math.hypot(bx - ax, by - ay)
        if length <= 0.0:
            continue
        ux, uy = (bx - ax) / length, (by - ay) / length
        t0, t1 = _clip_to_squares(ax, ay, ux, uy, length, lo_x - 0.5 * res, lo_y - 0.5 * res, 2.0 * res)
        hit = t1 >= t0
        found += hit
        t0, t1 = np.where(hit, t0, 0.0), np.where(hit, t1, 0.0)
        for k, v in enumerate((ax + t0 * ux, ay + t0 * uy, ax + t1 * ux, ay + t1 * uy)):
            out[k][hit] = v[hit]
    for v in out:
        v[found != 1] = np.nan
    return out[0], out[1], out[2], out[3]


def _corners(spec: GridSpec, cells: npt.NDArray[np.int64]) -> tuple[F64, F64]:
    """The lower-left corners of the cells' squares."""
    rows, cols = cells // spec.width, cells % spec.width
    x: F64 = spec.origin_x + cols.astype(np.float64) * spec.resolution
    y: F64 = spec.origin_y + rows.astype(np.float64) * spec.resolution
    return x, y


def _clip_to_squares(  # noqa: PLR0917 (one segment, many squares)
    ax: float, ay: float, ux: float, uy: float, length: float, lo_x: F64, lo_y: F64, size: float
) -> tuple[F64, F64]:
    """The part [t0, t1] of the segment a + t u, 0 ≤ t ≤ length, inside each square [lo, lo + size]²
    (t1 < t0: none). Liang-Barsky."""
    t0 = np.zeros(lo_x.shape[0])
    t1 = np.full(lo_x.shape[0], length)
    for p, u, lo in ((ax, ux, lo_x), (ay, uy, lo_y)):
        if abs(u) < 1e-12:
            outside = (p < lo) | (p > lo + size)
            t1 = np.where(outside, -np.inf, t1)
            continue
        a = (lo - p) / u
        b = (lo + size - p) / u
        t0 = np.maximum(t0, np.minimum(a, b))
        t1 = np.minimum(t1, np.maximum(a, b))
    return t0, t1
