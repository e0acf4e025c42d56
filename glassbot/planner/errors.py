"""Why a plan could not be made. Catch `PlanError` for any of them.

The messages are meant for an operator: they give the point in world metres, the cell, and the
reason (which class of cell, which policy), e.g.
``goal (3.10, 1.05) m is too near an obstacle: cell (7, 20) is within 0.30 m of a blocked cell's
centre (inscribed radius 0.19 m + half a cell diagonal 0.11 m + margin 0.00 m)``.
"""

from __future__ import annotations

from glassbot.errors import GlassbotError
from glassbot.mapper.grid import Cell


class PlanError(GlassbotError):
    """No plan: the request or the map does not allow one."""


class OutsideGrid(PlanError):
    """The start or the goal lies outside the map."""

    def __init__(self, message: str, *, xy: tuple[float, float], cell: Cell) -> None:
        super().__init__(message)
        self.xy = xy
        self.cell = cell


class GoalBlocked(PlanError):
    """The goal is in a blocked cell or in the region around one that the robot's centre may not enter
    (the paper mode's inflation, the cost mode's lethal cells)."""

    def __init__(
        self,
        message: str,
        *,
        xy: tuple[float, float],
        cell: Cell,
        in_inflation: bool,
        blockers: tuple[Cell, ...] = (),
    ) -> None:
        super().__init__(message)
        self.xy = xy
        self.cell = cell
        self.in_inflation = in_inflation  # False: the cell itself is blocked
        self.blockers = blockers  # the blocked cells that make the goal unusable


class StartBlocked(PlanError):
    """The start is in a blocked cell, or so deep in the inflation that no free cell is near."""

    def __init__(self, message: str, *, xy: tuple[float, float], cell: Cell) -> None:
        super().__init__(message)
        self.xy = xy
        self.cell = cell


class Unreachable(PlanError):
    """Start and goal are both usable, but no path joins them through free cells."""

    def __init__(self, message: str, *, start: tuple[float, float], goal: tuple[float, float]) -> None:
        super().__init__(message)
        self.start = start
        self.goal = goal
