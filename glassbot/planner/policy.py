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
def _classify(classes: npt.NDArray[np.int8], table: BoolGrid, out: BoolGrid) -> int:
    """out = table[classes] over flat arrays; returns the number of values that are not a class."""
    n_classes = table.shape[0]
    bad = 0
    for i in range(classes.shape[0]):
        v = classes[i]
        if v < 0 or v >= n_classes:
            bad += 1
            out[i] = True
        else:
            out[i] = table[v]
    return bad


def blocked_cells(classes: npt.NDArray[np.int8], config: PlannerConfig) -> BoolGrid:
    """The cells blocked by the policy, before inflation (a new ``(H, W)`` bool array)."""
    cls = np.ascontiguousarray(classes, dtype=np.int8)
    if cls.ndim != 2:
        raise ValueError(f"classes must be a 2-D array, got shape {cls.shape}")
    out = np.empty(cls.shape, dtype=np.bool_)
    bad = _classify(cls.reshape(-1), blocking_table(config), out.reshape(-1))
    if bad:
        raise ValueError(f"classes holds {bad} values that are not a CellClass (0..{N_CLASSES - 1})")
    return out
