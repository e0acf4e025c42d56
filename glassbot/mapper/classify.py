"""Counter layer → CellClass layer, shared by both mappers."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.mapper.grid import CellClass, GridSpec

# Plain ints, so the kernel compiles them in as constants.
_UNKNOWN = int(CellClass.UNKNOWN)
_FREE = int(CellClass.FREE)
_CANDIDATE = int(CellClass.CANDIDATE)
_OBSTACLE = int(CellClass.OBSTACLE)


@njit
def classify_counts(
    counts: npt.NDArray[Any],
    seen: npt.NDArray[np.bool_],
    candidate_min: int,
    obstacle_min: int,
    out: npt.NDArray[np.int8],
) -> None:
    """counts ≥ obstacle_min → OBSTACLE, ≥ candidate_min → CANDIDATE, else FREE if seen, else UNKNOWN."""
    for i in range(counts.shape[0]):
        c = counts[i]
        if c >= obstacle_min:
            out[i] = _OBSTACLE
        elif c >= candidate_min:
            out[i] = _CANDIDATE
        elif seen[i]:
            out[i] = _FREE
        else:
            out[i] = _UNKNOWN


def classify_into(
    counts: npt.NDArray[Any],
    seen: npt.NDArray[np.bool_],
    candidate_min: int,
    obstacle_min: int,
    *,
    spec: GridSpec,
    out: npt.NDArray[np.int8] | None,
) -> npt.NDArray[np.int8]:
    """The class layer [row, col] of flat `counts` and `seen`, into `out` when given (no allocation)."""
    if out is None:
        out = np.empty(spec.shape, dtype=np.int8)
    elif out.shape != spec.shape or out.dtype != np.int8 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous int8 array of shape {spec.shape}")
    classify_counts(counts, seen, candidate_min, obstacle_min, out.reshape(-1))
    return out
