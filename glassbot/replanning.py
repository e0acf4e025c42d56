"""Missions outlast a passing map state: a planning failure the map may undo is waited out, not final.

The map the planner reads changes while a mission runs: close-range echoes mark a pane the robot
just met, a phantom comes and goes, the robot's own start cell fills with fresh evidence. So a
failed plan ends the mission at once only when waiting cannot help:

- `OutsideGrid` (the start or the goal is off the map): final;
- `GoalBlocked` at mission start whose blocking cells are *established* (blocked for
  ``daemon.established_obstacle_s`` and more, e.g. a wall the laser has seen for a while; never a
  pane inferred from mirror images alone, which later views may withdraw): refused in the reply,
  as a ``goto`` into a wall should be;
- everything else (`StartBlocked`, `GoalBlocked` in fresh cells, `Unreachable` on this map), and a
  `GoalBlocked` once the mission runs, whatever blocks the goal: the daemon holds the robot (zero
  velocity), plans again as the map changes, and fails the mission with the last planner error
  only when no plan has come for ``daemon.plan_retry_s``. What blocks a goal after it was accepted
  has been mapped since, fresh by definition: two echoes of a mirror image of the corridor's wall,
  seen through an office's glass front from 5 m, established after a second, ended a mission at
  its sixth second (bench/worlds/office_front, seed 0); the glass-aware mapper clears such a row
  once it finds the pane.

`PlanRetry` is the clock of one mission's waiting (time is passed in: a test can play it with any
numbers); `ObstacleAge` remembers since when each cell has been blocked.

`RefusedWay` settles a disagreement between the planner and the stopping box. The planner keeps a
path the inscribed radius clear of where obstacles lie; the box is the robot's footprint ahead, and
a robot a centimetre off its path, or one whose footprint is wider than its inscribed circle, can
stand facing its waypoint with an obstacle in the box for ever while every replan sends it the same
way. After `after_s` of that, the cells under the box ahead of the robot are refused: blocked for
the planner for the rest of the mission, which finds another way. When the refused cells leave no
way at all, they are forgotten and the way is tried again (`retry`), at most `RETRIES` times a
mission; after that the mission waits and fails like any unreachable goal. The box refused a glass
room's only door when the robot came at it askew, and the mission drove round the room looking for
another, then failed `unreachable` (glass_room, seed 1, recorded): from another side, on a map
that has changed since, the box may let it through. The goal's clearance is refused last, when the
box holds nothing else new: refused, it blocks the goal from every side. The safety box reads the map's
classes as they are, and the refused cells as whole squares (`Daemon._surfaces`): it holds the
robot wherever it did before.
"""

from __future__ import annotations

import enum

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.mapper.grid import Cell, GridSpec
from glassbot.planner import GoalBlocked, OutsideGrid, PlanError


class Outcome(enum.Enum):
    PLANNED = "planned"
    WAITING = "waiting"  # no plan yet: hold the robot and try again
    FAILED = "failed"  # the mission ends


@njit
def _age(blocked: npt.NDArray[np.bool_], now: float, since: npt.NDArray[np.float64]) -> None:
    for i in range(blocked.shape[0]):
        if not blocked[i]:
            since[i] = np.inf
        elif since[i] == np.inf:
            since[i] = now


class ObstacleAge:
    """Since when each cell of a grid has been blocked without a break (monotonic seconds)."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self._since = np.full(shape, np.inf, dtype=np.float64)

    def update(
        self, blocked: npt.NDArray[np.bool_], now: float, revisable: npt.NDArray[np.bool_] | None = None
    ) -> None:
        """The cells blocked in the latest map; a cell that is not restarts its clock, and so does a
        `revisable` one (a pane inferred from mirror images alone: later views may withdraw it, so a
        goal it blocks is waited for, never refused)."""
        b = np.ascontiguousarray(blocked, dtype=np.bool_)
        if b.shape != self._since.shape:
            raise ValueError(f"blocked has shape {b.shape}, the grid is {self._since.shape}")
        if revisable is not None:
            b = b & ~revisable
        _age(b.reshape(-1), now, self._since.reshape(-1))

    def blocked_for(self, cell: Cell, now: float) -> float:
        """How long `cell` has been blocked (0 when it is not)."""
        since = float(self._since[cell])
        return max(0.0, now - since) if np.isfinite(since) else 0.0

    def established(self, cells: tuple[Cell, ...], now: float, min_s: float) -> bool:
        """Whether any of `cells` has been blocked for `min_s` seconds or more."""
        return any(self._since[c] <= now - min_s for c in cells)


def is_final(err: PlanError, *, goal_established: bool, running: bool = False) -> bool:
    """Whether `err` refuses a mission at its start, or (`running`) ends it at once (see the module
    doc); `goal_established`: the cells that block the goal (`GoalBlocked.blockers`) are established
    obstacles."""
    if isinstance(err, OutsideGrid):
        return True
    return isinstance(err, GoalBlocked) and goal_established and not running


class PlanRetry:
    """How long one mission has been without a plan, and whether to keep waiting."""

    def __init__(self, limit_s: float) -> None:
        self.limit_s = limit_s
        self.waiting_since: float | None = None
        self.last_error: PlanError | None = None

    def failed(self, err: PlanError, now: float, *, final: bool) -> Outcome:
        """A plan failed at `now`: WAITING while the mission may still get one, else FAILED."""
        self.last_error = err
        if final:
            return Outcome.FAILED
        if self.waiting_since is None:
            self.waiting_since = now
        return Outcome.FAILED if now - self.waiting_since >= self.limit_s else Outcome.WAITING

    def planned(self, now: float) -> float:
        """A plan came: the wait is over; returns how long it was (0 when there was none)."""
        waited = 0.0 if self.waiting_since is None else now - self.waiting_since
        self.waiting_since = None
        self.last_error = None
        return waited

    def waited(self, now: float) -> float:
        return 0.0 if self.waiting_since is None else now - self.waiting_since


class RefusedWay:
    """The cells of a way that the stopping box refused, holding the robot facing it for `after_s`."""

    RETRIES = 2  # times a mission tries a refused way again when it is the only one

    def __init__(self, size: int, after_s: float, spare: npt.NDArray[np.bool_] | None = None) -> None:
        self.cells = np.zeros(size, dtype=np.bool_)  # flat, refused for the rest of the mission
        self.after_s = after_s
        # Refused only when nothing else in the box is new: the goal's clearance (goal_clearance).
        # Refused, it blocks the goal from every side; a goal the box refuses from one side may
        # still be reached from another.
        self.spare = spare
        self.refusals = 0
        self.retries = 0
        self._since: float | None = None

    def retry(self) -> npt.NDArray[np.bool_] | None:
        """The refused cells leave the planner no way: forget them for another try (at most
        `RETRIES` times). Returns what was forgotten, for `restore`; None when nothing was."""
        if self.retries >= self.RETRIES or not self.cells.any():
            return None
        forgotten = self.cells.copy()
        self.cells[:] = False
        self.retries += 1
        self._since = None
        return forgotten

    def restore(self, forgotten: npt.NDArray[np.bool_]) -> None:
        """The try without them found no way either: they were not what stood in it."""
        self.cells |= forgotten
        self.retries -= 1

    def released(self) -> None:
        """The robot drives, turns, or is held for another reason: the box's hold is over."""
        self._since = None

    def held(self, now: float, in_box: npt.NDArray[np.int64]) -> bool:
        """The box holds the robot at `now`, lying over the cells `in_box` (flat indices); True when the
        hold has lasted `after_s` and some of them are newly refused."""
        if self._since is None:
            self._since = now
        if now - self._since < self.after_s:
            return False
        self._since = now  # a hold that goes on counts anew from here
        new = in_box[~self.cells[in_box]]
        if self.spare is not None and not self.spare[new].all():
            new = new[~self.spare[new]]
        if new.size == 0:
            return False
        self.cells[new] = True
        self.refusals += 1
        return True


def goal_clearance(grid: GridSpec, goal: tuple[float, float], radius_m: float) -> npt.NDArray[np.bool_]:
    """The cells (flat) whose centres lie within `radius_m` of the goal cell's centre: blocked as
    whole squares, any of them blocks the goal (planner.lethal_radius_m)."""
    row, col = grid.world_to_cell(*goal)
    rows, cols = np.indices(grid.shape)
    d = np.hypot(rows - row, cols - col) * grid.resolution
    near: npt.NDArray[np.bool_] = d <= radius_m * (1.0 + 1e-9)
    return near.reshape(-1)
