"""Why a plan could not be made. Catch `PlanError` for any of them.

The messages are meant for an operator: they give the point in world metres, the cell, and the
reason (which class of cell, which policy), e.g.
``goal (3.10, 1.05) m is inside the inflation: cell (7, 20) is within 0.31 m (robot radius 0.26 m +
margin 0.05 m) of a blocked cell``.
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
    """The goal is in a blocked cell or within the robot's radius (+ margin) of one."""

    def __init__(self, message: str, *, xy: tuple[float, float], cell: Cell, in_inflation: bool) -> None:
        super().__init__(message)
        self.xy = xy
        self.cell = cell
        self.in_inflation = in_inflation  # False: the cell itself is blocked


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
