"""From which directions a cell's echoes came: a diffuse surface echoes to every side that sees it, a
clean pane only near its normal.

A pane returns the beam only within its specular lobe, a few degrees either side of its normal (beyond
it the echo is the faint backscatter of dust, or none), so the beams that echo from one of its cells
all run within some 25° of one another, wherever the robot stood. A post, a jamb or a wall is seen
from wherever the robot passes it. So a cell whose direct echoes came from directions that span a
wide arc is a diffuse surface, and its echoes show all of it that lies in the cell; a narrow arc says
nothing (a wall seen from one spot looks the same as glass).

Directions are taken modulo 180° (a surface's two faces share its normal), in `SECTORS` sectors of
2.8°, one bit each of a uint64 per cell.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit

SECTORS = 64
SECTOR_DEG = 180.0 / SECTORS

_FULL = np.uint64(0xFFFF_FFFF_FFFF_FFFF)


@njit
def _sector(dx: float, dy: float) -> int:
    """The sector of the direction (dx, dy), modulo 180°."""
    a = math.atan2(dy, dx) % math.pi
    return min(SECTORS - 1, int(a / math.pi * SECTORS))


@njit
def direction_bit(dx: float, dy: float) -> np.uint64:
    """The bit of the sector of the beam direction (dx, dy), modulo 180°."""
    return np.uint64(1) << np.uint64(_sector(dx, dy))


@njit
def seen_along(mask: np.uint64, dx: float, dy: float, spread: int) -> bool:
    """Whether `mask` holds the sector of the direction (dx, dy), or one within `spread` sectors of
    it: glass returns a beam only from the directions it was seen to echo to."""
    k = _sector(dx, dy)
    window = np.uint64(0)
    for j in range(k - spread, k + spread + 1):
        window |= np.uint64(1) << np.uint64(j % SECTORS)
    return bool(mask & window)


def _rotate(m: npt.NDArray[np.uint64], k: int) -> npt.NDArray[np.uint64]:
    """The sectors turned by k (the circle of 180° closes on itself)."""
    turned: npt.NDArray[np.uint64] = ((m << np.uint64(k)) | (m >> np.uint64(SECTORS - k))) & _FULL
    return turned


def widest_arc_deg(masks: npt.NDArray[np.uint64]) -> npt.NDArray[np.float64]:
    """Per mask, the widest arc of sectors that hold echoes, one empty sector between two bridged
    (a robot that moves steadily sweeps the directions, but not every sector of 2.8°), in degrees."""
    m = np.asarray(masks, dtype=np.uint64)
    m = m | (_rotate(m, 1) & _rotate(m, SECTORS - 1))
    run = np.zeros(m.shape, dtype=np.int64)
    # Each round keeps the sectors whose next one holds echoes too: a run of n lasts n rounds.
    for _ in range(SECTORS):
        alive = m != 0
        if not alive.any():
            break
        run += alive
        m = m & _rotate(m, SECTORS - 1)
    return run.astype(np.float64) * SECTOR_DEG
