"""Close-range obstacles: the echoes under D_min that the paper's mapper drops, kept for the planner.

Algorithm 1 line 2 ignores every range under D_min (0.5 m, the LMS100's specified range). Near glass
that is where the pane shows itself: its strong specular echo comes back only near normal incidence,
so the nearest point of a pane is exactly the one the robot sees when it is closest. A pane the robot
came to at an angle is in no SDC cell, the planner routes through it, and the safety box, which does
read these ranges, holds the robot in front of it for ever.

This layer counts the echoes between `SELF_RANGE_M` (the robot itself, dazzle) and `max_range_m` per
cell, like the raw map does, and a cell with `min_hits` of them is an obstacle for the planner. The
daemon sets `max_range_m` to D_min or the depth of the safety's stopping box, whichever is farther:
what holds the robot must be in the planner's map, and a standing robot maps nothing with the paper's
mapper (Alg. 1 l.8). It is not the paper's map: the WDC/SDC counters never see these echoes. Nothing
is ever cleared, as SDC is never cleared: a beam that later passes the cell cannot prove it empty when
the cell may be glass (the paper's assumption 3, a static world).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.mapper.directions import direction_bit
from glassbot.mapper.geometry import IntArray, scan_cells
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapper.mirror import sub_bit
from glassbot.types import LaserScan, Pose2D

# Echoes closer than this to the sensor are the robot itself or dazzle, not an obstacle.
SELF_RANGE_M = 0.05


@njit
def mark_echoes(  # noqa: PLR0917 (a numba kernel)
    ranges: npt.NDArray[np.float32],
    cells: IntArray,
    angle0: float,
    increment: float,
    sx: float,
    sy: float,
    origin_x: float,
    origin_y: float,
    res: float,
    sub_mask: npt.NDArray[np.uint16],
    dir_mask: npt.NDArray[np.uint64],
) -> None:
    """For every beam with a cell (`cells[i]` >= 0), the sub-square its echo fell in and the sector of
    its direction (beam i at `angle0` + i `increment`, from the sensor at (sx, sy))."""
    for i in range(ranges.shape[0]):
        c = cells[i]
        if c < 0:
            continue
        a = angle0 + i * increment
        dx = math.cos(a)
        dy = math.sin(a)
        r = ranges[i]
        sub_mask[c] |= sub_bit(sx + r * dx, sy + r * dy, origin_x, origin_y, res)
        dir_mask[c] |= direction_bit(dx, dy)


class NearRangeObstacles:
    def __init__(self, spec: GridSpec, max_range_m: float, min_hits: int) -> None:
        """`min_hits` echoes under `max_range_m` make a cell an obstacle; 0 turns the layer off."""
        if min_hits < 0:
            raise ValueError(f"min_hits must be 0 (off) or more, got {min_hits}")
        self.spec = spec
        self.min_hits = min_hits
        self._d_max = math.nextafter(max_range_m, 0.0)  # under, not at: Alg. 1 l.2's D_min is inclusive
        self._hits = np.zeros(spec.width * spec.height, dtype=np.int32)
        # Where in each cell its close echoes fell, and from which directions (mapper/directions.py).
        self._sub_mask = np.zeros(spec.width * spec.height, dtype=np.uint16)
        self._dirs = np.zeros(spec.width * spec.height, dtype=np.uint64)
        self._cells: IntArray = np.full(0, -1, dtype=np.int64)
        self._blocked: IntArray = np.zeros(0, dtype=np.int64)  # flat indices of the cells at min_hits

    @property
    def hits(self) -> npt.NDArray[np.int32]:
        return self._hits.reshape(self.spec.shape)

    @property
    def sub_mask(self) -> npt.NDArray[np.uint16]:
        """Per cell, the sub-squares its close echoes fell in (`mirror.sub_bit`)."""
        return self._sub_mask.reshape(self.spec.shape)

    @property
    def dirs(self) -> npt.NDArray[np.uint64]:
        """Per cell, the sectors of the directions its close echoes came from."""
        return self._dirs.reshape(self.spec.shape)

    @property
    def blocked(self) -> IntArray:
        """Flat indices of the obstacle cells, in the order they became obstacles."""
        return self._blocked.copy()

    def layers(self) -> dict[str, npt.NDArray[Any]]:
        """What a saved map keeps of this layer, [row, col] copies: the echo counts, and where in
        their cells and whence the echoes came."""
        return {
            "near_hits": self.hits.copy(),
            "near_mask": self.sub_mask.copy(),
            "near_dirs": self.dirs.copy(),
        }

    def restore(self, layers: Mapping[str, npt.NDArray[Any]]) -> None:
        """A saved map's `layers()`, its obstacles with them. A save without the layer changes
        nothing; one without where and whence its echoes came knows neither (each cell keeps its
        square)."""
        shape = self.spec.shape
        saved = {k: a for k, a in layers.items() if k.startswith("near_") and np.shape(a) == shape}
        if "near_hits" not in saved:
            return
        self._hits[:] = np.asarray(saved["near_hits"]).reshape(-1)
        self._sub_mask[:] = np.asarray(saved["near_mask"]).reshape(-1) if "near_mask" in saved else 0
        self._dirs[:] = np.asarray(saved["near_dirs"]).reshape(-1) if "near_dirs" in saved else 0
        self._blocked = np.flatnonzero(self._hits >= self.min_hits) if self.min_hits else self._blocked[:0]

    def update(self, scan: LaserScan, sensor_pose: Pose2D) -> int:
        """Count one scan's close echoes from `sensor_pose` (robot ⊕ mount); returns the new obstacles."""
        if self.min_hits == 0:
            return 0
        ranges = np.ascontiguousarray(scan.ranges, dtype=np.float32)
        if ranges.shape[0] != self._cells.shape[0]:
            self._cells = np.full(ranges.shape[0], -1, dtype=np.int64)
        spec = self.spec
        scan_cells(ranges, scan, sensor_pose, SELF_RANGE_M, self._d_max, spec=spec, out=self._cells)
        mark_echoes(
            ranges, self._cells, float(sensor_pose.theta + scan.angle_min), float(scan.angle_increment),
            float(sensor_pose.x), float(sensor_pose.y), spec.origin_x, spec.origin_y, spec.resolution,
            self._sub_mask, self._dirs,
        )  # fmt: skip
        cells = self._cells[self._cells >= 0]
        if cells.size == 0:
            return 0
        before = self._hits[cells].copy()
        np.add.at(self._hits, cells, 1)
        crossed = np.unique(cells[(before < self.min_hits) & (self._hits[cells] >= self.min_hits)])
        if crossed.size:
            self._blocked = np.concatenate((self._blocked, crossed))
        return int(crossed.size)

    def mark(self, classes: npt.NDArray[np.int8]) -> None:
        """Make the close-range obstacle cells OBSTACLE in a [row, col] class map (in place)."""
        if self._blocked.size:
            classes.reshape(-1)[self._blocked] = CellClass.OBSTACLE
