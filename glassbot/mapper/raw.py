"""The baseline of Table 3, "using only data from LRF": every echo counts as a hit on its cell.

No run logic, no motion gate (`moved` is accepted for the common signature and ignored): the plain
LRF map keeps everything the laser returned, reflection phantoms included, which is what Figure 13b
shows. Beams are filtered and placed exactly as for the paper's mapper (Eq. 1 with the mount,
D_min ≤ d ≤ D_max, endpoints off the grid counted and ignored).

`classify()`: hits ≥ `MapperConfig.raw_min_hits` (default 1: any echo) → OBSTACLE; otherwise FREE
where some beam reached the cell, UNKNOWN elsewhere. The raw map has no CANDIDATE class.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot.config import MapperConfig
from glassbot.jit import njit
from glassbot.mapper.classify import classify_into
from glassbot.mapper.geometry import IntArray, line_buffer, mark_seen, scan_cells
from glassbot.mapper.grid import GridSpec
from glassbot.types import LaserScan, Pose2D


@njit
def count_hits(cells: IntArray, hits: npt.NDArray[np.int64]) -> None:
    for i in range(cells.shape[0]):
        if cells[i] >= 0:
            hits[cells[i]] += 1


class RawMapper:
    def __init__(self, spec: GridSpec, config: MapperConfig) -> None:
        self.spec = spec
        self.config = config
        size = spec.width * spec.height
        self._hits = np.zeros(size, dtype=np.int64)
        self._seen = np.zeros(size, dtype=np.bool_)
        self._line = line_buffer(spec)
        self._cells = np.full(0, -1, dtype=np.int64)
        self._supercover = config.raster == "supercover"
        self.scans = 0
        self.beams_out_of_range = 0
        self.beams_off_grid = 0

    @property
    def hits(self) -> npt.NDArray[np.int64]:
        return self._hits.reshape(self.spec.shape)

    @property
    def seen(self) -> npt.NDArray[np.bool_]:
        return self._seen.reshape(self.spec.shape)

    def layers(self) -> dict[str, npt.NDArray[Any]]:
        return {"hits": self.hits.copy(), "seen": self.seen.copy(), "classes": self.classify()}

    def update(self, scan: LaserScan, sensor_pose: Pose2D, moved: bool) -> None:
        """One scan from `sensor_pose` (robot ⊕ mount). `moved` is ignored: the raw map has no gate."""
        del moved
        cfg = self.config
        spec = self.spec
        ranges = np.ascontiguousarray(scan.ranges, dtype=np.float32)
        if ranges.shape[0] != self._cells.shape[0]:
            self._cells = np.full(ranges.shape[0], -1, dtype=np.int64)
        self.scans += 1
        r_row, r_col = spec.world_to_cell(sensor_pose.x, sensor_pose.y)
        if not spec.contains(r_row, r_col):
            return
        n_invalid, n_outside = scan_cells(
            ranges, scan, sensor_pose, cfg.d_min_m, cfg.d_max_m, spec=spec, out=self._cells
        )
        self.beams_out_of_range += n_invalid
        self.beams_off_grid += n_outside
        count_hits(self._cells, self._hits)
        mark_seen(
            self._cells, r_row, r_col, spec.width, spec.height, self._seen, self._line, self._supercover
        )

    def classify(self, out: npt.NDArray[np.int8] | None = None) -> npt.NDArray[np.int8]:
        m = self.config.raw_min_hits
        return classify_into(self._hits, self._seen, m, m, spec=self.spec, out=out)
