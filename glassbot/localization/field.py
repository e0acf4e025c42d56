"""The map as the matcher sees it: which cells to match against, where in them the echoes lie, and the
coarse likelihood field of the correlative search.

- ``target``: the cells a beam may be matched to — the mapper's direct, confirmed obstacles
  (`targets.py` decides which). Updated after every mapper update; the few cells that change are
  stamped into the coarse field, and the field is rebuilt only when a cell stops being a target
  (the glass-aware mapper clears ghosts retroactively).
- ``echo`` (columns `MX`, `MY`, `CXX`, `CXY`, `CYY`) and ``count``: the mean position of the echoes
  that fell in each cell and their covariance (running estimates over the last `COUNT_CAP`). A 15 cm
  cell places a wall anywhere within 7.5 cm of its centre; the mean puts it where the echoes were, so
  the refinement is accurate to well under a cell, and the covariance tells the wall's direction in
  the cell from a corner or a post. A cell without echoes of its own (a loaded map without these
  layers) stands at its centre.
- ``coarse``: per cell, ``exp(-d² / 2)`` of the distance d (in cells) to the nearest target cell
  within `radius` cells, else 0: Olson's smoothed lookup table, read without interpolation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.types import Pose2D

_OBSTACLE = int(CellClass.OBSTACLE)
# Columns of MatchMap.echo.
MX, MY, CXX, CXY, CYY = range(5)
ECHO_LAYERS = ("echo_mean_x", "echo_mean_y", "echo_cov_xx", "echo_cov_xy", "echo_cov_yy")
# The running mean of a cell's echoes weighs the last this many: it follows a wall that the corrected
# poses move by a centimetre, and a uint16 count never overflows.
COUNT_CAP = 50
# A cell's statistics are those of the echoes in its (2 BLOCK + 1)² block of cells: an echo that noise
# put across a cell boundary still counts where its surface is (per cell, a wall near a boundary
# would be split into two truncated halves, each mean off the wall by a centimetre or more).
BLOCK = 1

BoolArray = npt.NDArray[np.bool_]
F32 = npt.NDArray[np.float32]


@njit
def stamp(cell: int, width: int, height: int, kernel: F32, radius: int, field: F32) -> None:  # noqa: PLR0917 (a numba kernel)
    """field = max(field, kernel) around one target cell."""
    row = cell // width
    col = cell % width
    for dr in range(-radius, radius + 1):
        r = row + dr
        if r < 0 or r >= height:
            continue
        for dc in range(-radius, radius + 1):
            c = col + dc
            if c < 0 or c >= width:
                continue
            k = r * width + c
            field[k] = max(field[k], kernel[dr + radius, dc + radius])


@njit
def rebuild_field(target: BoolArray, width: int, height: int, kernel: F32, radius: int, field: F32) -> None:  # noqa: PLR0917 (a numba kernel)
    field[:] = 0.0
    for i in range(target.shape[0]):
        if target[i]:
            stamp(i, width, height, kernel, radius, field)


@njit
def update_targets(  # noqa: PLR0917 (a numba kernel)
    classes: npt.NDArray[np.int8],
    panes: BoolArray,
    ghosts: npt.NDArray[np.int32],
    hits: npt.NDArray[np.int32],
    target: BoolArray,
    width: int,
    height: int,
    kernel: F32,
    radius: int,
    field: F32,
) -> tuple[int, int]:
    """target = OBSTACLE, less pane cells and cells with more ghost than direct echoes (when the mapper
    has those layers: `panes` non-empty). New targets are stamped at once; returns (added, removed)."""
    glass = panes.shape[0] > 0
    added = 0
    removed = 0
    for i in range(classes.shape[0]):
        t = classes[i] == _OBSTACLE
        if t and glass and (panes[i] or ghosts[i] > hits[i]):
            t = False
        if t == target[i]:
            continue
        target[i] = t
        if t:
            added += 1
            stamp(i, width, height, kernel, radius, field)
        else:
            removed += 1
    return added, removed


@njit
def accumulate(  # noqa: PLR0917 (a numba kernel)
    px: npt.NDArray[np.float64],
    py: npt.NDArray[np.float64],
    n: int,
    sx: float,
    sy: float,
    stheta: float,
    origin_x: float,
    origin_y: float,
    resolution: float,
    width: int,
    height: int,
    echo: F32,
    count: npt.NDArray[np.uint16],
    cap: int,
) -> None:
    """Each end point (px, py in the sensor frame, the sensor at sx, sy, stheta) updates the mean
    position and covariance of the cells of its block (Welford's running estimates, up to `cap`)."""
    c = math.cos(stheta)
    s = math.sin(stheta)
    for i in range(n):
        x = sx + c * px[i] - s * py[i]
        y = sy + s * px[i] + c * py[i]
        col = math.floor((x - origin_x) / resolution)
        row = math.floor((y - origin_y) / resolution)
        if row < 0 or row >= height or col < 0 or col >= width:
            continue
        for r in range(max(0, row - BLOCK), min(height, row + BLOCK + 1)):
            for cc in range(max(0, col - BLOCK), min(width, col + BLOCK + 1)):
                _add(r * width + cc, x, y, echo, count, cap)


@njit
def _add(k: int, x: float, y: float, echo: F32, count: npt.NDArray[np.uint16], cap: int) -> None:  # noqa: PLR0917 (a numba kernel)
    n = count[k]
    if n >= cap:
        return
    n += 1
    count[k] = n
    dx = x - echo[k, MX]
    dy = y - echo[k, MY]
    echo[k, MX] += dx / n
    echo[k, MY] += dy / n
    ex = x - echo[k, MX]
    ey = y - echo[k, MY]
    echo[k, CXX] += (dx * ex - echo[k, CXX]) / n
    echo[k, CXY] += (dx * ey - echo[k, CXY]) / n
    echo[k, CYY] += (dy * ey - echo[k, CYY]) / n


def coarse_kernel(radius: int) -> F32:
    """exp(-d²/2) of the distance in cells, over a (2r+1)² window."""
    d = np.arange(-radius, radius + 1, dtype=np.float64)
    d2 = d[:, None] ** 2 + d[None, :] ** 2
    return np.exp(-d2 / 2.0).astype(np.float32)


class MatchMap:
    """The matcher's layers over the mapper's grid (flat arrays, as the kernels take them)."""

    def __init__(self, spec: GridSpec, gate_m: float) -> None:
        self.spec = spec
        n = spec.width * spec.height
        self.target = np.zeros(n, dtype=np.bool_)
        self.count = np.zeros(n, dtype=np.uint16)
        # Cells without echoes stand at their centres (built per row and column: no n-sized temporaries).
        xs, _ = spec.cell_centres(0, np.arange(spec.width))
        _, ys = spec.cell_centres(np.arange(spec.height), 0)
        self.echo = np.zeros((n, 5), dtype=np.float32)
        grid = self.echo.reshape(spec.height, spec.width, 5)
        grid[:, :, MX] = xs[None, :]
        grid[:, :, MY] = ys[:, None]
        self.coarse = np.zeros(n, dtype=np.float32)
        # The coarse field reaches as far as the gate: a beam ending where it is 0 is not matched.
        self.radius = max(2, math.ceil(gate_m / spec.resolution - 1e-9))
        self.kernel = coarse_kernel(self.radius)
        self.cells = 0  # target cells
        self.rebuilds = 0
        self._none_b = np.zeros(0, dtype=np.bool_)
        self._none_i = np.zeros(0, dtype=np.int32)

    def update(
        self,
        classes: npt.NDArray[np.int8],
        panes: BoolArray | None = None,
        ghosts: npt.NDArray[np.int32] | None = None,
        hits: npt.NDArray[np.int32] | None = None,
    ) -> None:
        """The targets after a mapper update (`targets.py` passes the glass-aware layers)."""
        spec = self.spec
        added, removed = update_targets(
            classes.reshape(-1),
            self._none_b if panes is None else panes.reshape(-1),
            self._none_i if ghosts is None else ghosts.reshape(-1),
            self._none_i if hits is None else hits.reshape(-1),
            self.target,
            spec.width,
            spec.height,
            self.kernel,
            self.radius,
            self.coarse,
        )
        self.cells += added - removed
        if removed:
            rebuild_field(self.target, spec.width, spec.height, self.kernel, self.radius, self.coarse)
            self.rebuilds += 1

    def add_points(
        self, px: npt.NDArray[np.float64], py: npt.NDArray[np.float64], n: int, sensor: Pose2D
    ) -> None:
        """A scan's end points (sensor frame), placed from `sensor`, into the cells' statistics."""
        spec = self.spec
        accumulate(
            px, py, n, float(sensor.x), float(sensor.y), float(sensor.theta),
            float(spec.origin_x), float(spec.origin_y), float(spec.resolution), spec.width, spec.height,
            self.echo, self.count, COUNT_CAP,
        )  # fmt: skip

    # ---- saved with the map ----------------------------------------------------------------------

    def layers(self) -> dict[str, npt.NDArray[Any]]:
        shape = self.spec.shape
        out: dict[str, npt.NDArray[Any]] = {
            name: self.echo[:, j].reshape(shape).copy() for j, name in enumerate(ECHO_LAYERS)
        }
        out["echo_count"] = self.count.reshape(shape).copy()
        return out

    def restore(self, layers: dict[str, npt.NDArray[Any]]) -> bool:
        """The echo statistics of a saved map, when it has them (else cells stand at their centres)."""
        names = (*ECHO_LAYERS, "echo_count")
        if not all(name in layers and layers[name].shape == self.spec.shape for name in names):
            return False
        for j, name in enumerate(ECHO_LAYERS):
            self.echo[:, j] = layers[name].reshape(-1)
        self.count[:] = np.minimum(layers["echo_count"].reshape(-1), COUNT_CAP)
        return True
