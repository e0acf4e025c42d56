"""Which cell classes the planner treats as blocked (before inflation).

The policy comes from `PlannerConfig`:

- OBSTACLE is always blocked; FREE never is.
- CANDIDATE (a possible glass surface the mapper has not confirmed) is blocked when
  ``candidates_blocked`` is true (the default: near glass, caution costs a detour, a mistake costs a
  pane).
- UNKNOWN (never observed) is free when ``unknown_free`` is true (the default: the robot explores
  optimistically and replans when the laser shows what is there), otherwise blocked.

Every blocked cell is inflated the same way, whatever its class.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from glassbot.config import PlannerConfig
from glassbot.jit import njit
from glassbot.mapper.grid import CellClass
from glassbot.planner.layout import BoolGrid

N_CLASSES = len(CellClass)
assert N_CLASSES == 4  # _classify spells out the four classes


def blocking_table(config: PlannerConfig) -> BoolGrid:
    """``table[cls]`` is True when cells of class `cls` are blocked under `config`."""
    table = np.zeros(N_CLASSES, dtype=np.bool_)
    table[CellClass.UNKNOWN] = not config.unknown_free
    table[CellClass.FREE] = False
    table[CellClass.CANDIDATE] = config.candidates_blocked
    table[CellClass.OBSTACLE] = True
    return table


def why_blocked(cls: int, config: PlannerConfig) -> str:
    """A phrase for an error message: why a cell of class `cls` is blocked."""
    name = CellClass(cls).name
    if cls == CellClass.CANDIDATE:
        return f"{name} (a possible glass surface; planner.candidates_blocked is true)"
    if cls == CellClass.UNKNOWN:
        return f"{name} (never observed; planner.unknown_free is false)"
    return name


@njit
def _classify(
    classes: npt.NDArray[np.uint8], table: npt.NDArray[np.uint8], out: npt.NDArray[np.uint8]
) -> bool:
    """out = table[classes] over flat arrays; False when a value is not a class (0..3).

    The table is a 4-bit mask and the check a separate OR of all values (the int8 map seen as uint8
    is below 4 exactly when every value is a class): two loops LLVM vectorises, ~10x a gather.
    """
    seen = 0
    for i in range(classes.shape[0]):
        seen |= classes[i]
    bits = np.uint32(table[0] | (table[1] << 1) | (table[2] << 2) | (table[3] << 3))
    for i in range(classes.shape[0]):
        out[i] = (bits >> (classes[i] & 3)) & 1
    return seen < 4


def blocked_cells(classes: npt.NDArray[np.int8], config: PlannerConfig) -> BoolGrid:
    """The cells blocked by the policy, before inflation (a new ``(H, W)`` bool array)."""
    given = np.asarray(classes)
    if given.dtype != np.int8:
        if not np.issubdtype(given.dtype, np.integer):
            raise ValueError(f"classes must be an integer (int8) array, got {given.dtype}")
        if given.size and (given.min() < 0 or given.max() >= N_CLASSES):
            raise ValueError(f"classes holds values that are not a CellClass (0..{N_CLASSES - 1})")
    cls = np.ascontiguousarray(given, dtype=np.int8)
    if cls.ndim != 2:
        raise ValueError(f"classes must be a 2-D array, got shape {cls.shape}")
    out = np.empty(cls.shape, dtype=np.bool_)
    table = blocking_table(config).view(np.uint8)
    if not _classify(cls.reshape(-1).view(np.uint8), table, out.reshape(-1).view(np.uint8)):
        bad = int(np.count_nonzero((cls < 0) | (cls >= N_CLASSES)))
        raise ValueError(f"classes holds {bad} values that are not a CellClass (0..{N_CLASSES - 1})")
    return out
