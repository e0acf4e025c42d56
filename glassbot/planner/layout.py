"""The padded layout the kernels share.

Every kernel works on arrays of shape ``(H + 2, W + 2)``: the map with a one-cell border that is
blocked (and has cost -1). A neighbour of a map cell is then always inside the array, so the hot loops
walk a flat array with ``i ± 1`` and ``i ± (W + 2)`` and never test bounds, which is what keeps the
wavefront as fast as plain C. Public functions take and return ordinary ``(H, W)`` arrays; `interior`
is the zero-copy view that turns a padded array back into one.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
import numpy.typing as npt

from glassbot.mapper.grid import Cell

BoolGrid = npt.NDArray[np.bool_]
CostGrid = npt.NDArray[np.int32]

_T = TypeVar("_T", bound=np.generic)


def padded_blocked(blocked: npt.ArrayLike) -> BoolGrid:
    """A ``(H + 2, W + 2)`` copy of `blocked` with a blocked border."""
    b = np.asarray(blocked, dtype=np.bool_)
    if b.ndim != 2:
        raise ValueError(f"a grid must be 2-D, got shape {b.shape}")
    out = np.ones((b.shape[0] + 2, b.shape[1] + 2), dtype=np.bool_)
    out[1:-1, 1:-1] = b
    return out


def interior(padded: npt.NDArray[_T]) -> npt.NDArray[_T]:
    """The map part of a padded array (a view)."""
    return padded[1:-1, 1:-1]


def check_cell(shape: tuple[int, ...], cell: Cell, what: str) -> tuple[int, int]:
    """`cell` as plain ints, or ValueError when it lies outside a grid of `shape`."""
    r, c = int(cell[0]), int(cell[1])
    if not (0 <= r < shape[0] and 0 <= c < shape[1]):
        raise ValueError(f"{what} cell {(r, c)} is outside the {shape[0]} x {shape[1]} grid")
    return r, c
