"""Where an emulated laser's ranges come from.

The LMS100 emulator asks its `ScanSource` for each sweep; the world simulation provides one that
casts the beams from the simulated robot's true pose, and `FixedScanSource` serves tests that need
no world. Angles are in the sensor frame, counter-clockwise, 0 = straight ahead (the device's 90°).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt


class ScanSource(Protocol):
    def scan(
        self, t: float, angle_min: float, angle_increment: float, count: int
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint16]]:
        """Ranges in metres (0.0 = no echo) and RSSI of `count` beams; the sweep starts at sim time `t`."""
        ...


class FixedScanSource:
    """The same sweep every time: a circular room of `radius` metres, or the ranges given."""

    def __init__(self, radius: float = 3.0, ranges: npt.ArrayLike | None = None, rssi: int = 200) -> None:
        self._radius = radius
        self._ranges = None if ranges is None else np.asarray(ranges, dtype=np.float32)
        self._rssi = rssi

    def scan(
        self, t: float, angle_min: float, angle_increment: float, count: int
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint16]]:
        if self._ranges is not None:
            if len(self._ranges) != count:
                raise ValueError(f"fixed scan has {len(self._ranges)} beams, the device sweeps {count}")
            ranges = self._ranges.copy()
        else:
            ranges = np.full(count, self._radius, dtype=np.float32)
        rssi = np.where(ranges > 0, self._rssi, 0).astype(np.uint16)
        return ranges, rssi
