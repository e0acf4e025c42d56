"""`plan(classes, start, goal)`: the whole replan, from the mapper's cell classes to waypoints in metres.

Two modes (``planner.mode``, docs/planner.md):

- ``cost`` (the default): policy (which classes block) → cell costs around the robot's real footprint
  (`glassbot.planner.costs`: lethal within the inscribed radius, a decaying cost beyond) → least
  costs from the goal (`glassbot.planner.dijkstra`) → descent from the start → pruning that cuts no
  corner into dearer cells, keeping every doorway (pinch) → waypoints moved to the middle of their
  openings (`glassbot.planner.centre`).
- ``paper``: policy → inflation by the circumscribed radius + margin → the wavefront of Algorithm 3
  from the goal → descent from the start (Figure 10b) → pruning to the waypoints motion needs
  (Figure 10c).

The result keeps both paths, as the paper does: the grid path to watch for new obstacles
(`Plan.blocked_by`), the waypoints to drive.

Policies (from `PlannerConfig`, see docs/planner.md):

- which classes block: `glassbot.planner.policy` (OBSTACLE always, CANDIDATE when
  ``candidates_blocked``, UNKNOWN unless ``unknown_free``);
- a start or goal outside the grid: `OutsideGrid`;
- a goal in a blocked cell or in the region around one the robot's centre may not enter (inflated,
  lethal): `GoalBlocked` (no silent moving of goals: the operator asked for that point);
- a start in a blocked cell: `StartBlocked`; a start in that region only (the robot pressed against
  a wall) escapes to the nearest free cell within ``start_escape_m`` (`glassbot.planner.escape`),
  else `StartBlocked`;
- no path: `Unreachable`.

Waypoints are cell centres (in the cost mode moved across the path to the middle of the opening),
except the last, which is the exact goal; the start is not among them (the robot is there).
``length_m`` is the length of the polyline start → waypoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from glassbot.config import MapperConfig, PlannerConfig, RobotConfig
from glassbot.mapper.grid import Cell, GridSpec
from glassbot.planner import costs as cost_mode
from glassbot.planner.centre import centre_offsets, pinches
from glassbot.planner.descend import CellPath, descend_costs_padded, descend_padded
from glassbot.planner.dijkstra import least_costs_padded
from glassbot.planner.errors import GoalBlocked, OutsideGrid, StartBlocked, Unreachable
from glassbot.planner.escape import escape_path
from glassbot.planner.inflate import disk_offsets, inflate_padded, inflation_radius_m
from glassbot.planner.layout import BoolGrid, CostGrid, interior, padded_blocked
from glassbot.planner.policy import blocked_cells, blocking_table, why_blocked
from glassbot.planner.prune import prune_indices, prune_padded
from glassbot.planner.surfaces import CellSurfaces
from glassbot.planner.watch import first_blocked_cell
from glassbot.planner.wavefront import wavefront_padded

Point = tuple[float, float]


@dataclass(frozen=True, slots=True, eq=False)
class Plan:
    """A planned path: the grid path (to watch), the pruned waypoints in metres (to drive), its length."""

    grid: GridSpec
    start: Point
    goal: Point
    path: CellPath  # (N, 2) int32 rows, cols: every cell from the start cell to the goal cell
    escape_cells: int  # leading cells of `path` the robot's centre may not be in (a start escape); usually 0
    waypoint_cells: CellPath  # (M, 2) the pruned path, start cell and goal cell included
    waypoints: tuple[Point, ...]  # metres; the start excluded, the last one the exact goal
    length_m: float  # start → waypoints
    costs: CostGrid  # (H, W) cost to the goal (paper: steps, cost mode: summed step costs), -1: none
    config: PlannerConfig
    _surface: npt.NDArray[np.uint8] = field(repr=False)  # padded: inflated (0/1) or cell costs
    _block_level: int = field(repr=False)  # _surface >= this: the robot's centre may not be there
    _table: BoolGrid = field(repr=False)
    _disk: tuple[CellPath, CellPath] = field(repr=False)
    # The cells blocked when planned on where in them the obstacles lie (surfaces): (0, 0) otherwise.
    _planned: BoolGrid = field(repr=False, default_factory=lambda: np.zeros((0, 0), dtype=np.bool_))
    # The cells priced as where a glass screen may go on (`CellSurfaces.continuations`), flat.
    _priced: npt.NDArray[np.bool_] = field(repr=False, default_factory=lambda: np.zeros(0, dtype=np.bool_))

    @property
    def cells(self) -> list[Cell]:
        """The grid path as ``(row, col)`` tuples."""
        return [(int(r), int(c)) for r, c in self.path]

    @property
    def blocked(self) -> BoolGrid:
        """(H, W): where the robot's centre may not be (paper: inflated; cost mode: lethal)."""
        return np.asarray(interior(self._surface) >= self._block_level)

    @property
    def cell_costs(self) -> npt.NDArray[np.uint8] | None:
        """(H, W) the cost mode's cell costs (0 .. 252, LETHAL 253, BLOCKED 254); None in the paper mode."""
        return interior(self._surface) if self._block_level == cost_mode.LETHAL else None

    def first_blocked(self, classes: npt.NDArray[np.int8], begin: int = 0) -> int:
        """Index into `path` of the first cell from `begin` that `classes` blocks or makes unusable
        (inflated, lethal); -1: none."""
        cls = np.ascontiguousarray(classes, dtype=np.int8)
        if cls.shape != self.grid.shape:
            raise ValueError(f"classes has shape {cls.shape}, the plan's grid is {self.grid.shape}")
        rows = np.ascontiguousarray(self.path[:, 0])
        cols = np.ascontiguousarray(self.path[:, 1])
        disk_r, disk_c = self._disk
        return int(
            first_blocked_cell(
                cls, self._table, rows, cols, disk_r, disk_c, self.escape_cells, begin, self._planned
            )
        )

    def blocked_by(self, classes: npt.NDArray[np.int8], begin: int = 0) -> bool:
        """True when the grid path from `begin` on is blocked (or unusable) in the newer map `classes`."""
        return self.first_blocked(classes, begin) >= 0

    def repriced_by(self, continuations: npt.NDArray[np.bool_] | None, begin: int = 0) -> bool:
        """True when cells the plan did not price as where a glass screen may go on (`continuations`,
        (H, W), of a newer map) now lie within the lethal disk of the grid path from `begin` on: the
        path may run through a door's unseen side, and a replan would take it by the middle. Never in
        the paper mode nor for a plan made without `surfaces`, which do not price them."""
        if continuations is None or self._planned.size == 0 or begin >= self.path.shape[0]:
            return False
        new = continuations.reshape(-1) & ~self._priced if self._priced.size else continuations.reshape(-1)
        if not new.any():
            return False
        h, w = self.grid.shape
        disk_r, disk_c = self._disk
        rows = self.path[begin:, 0, None] + disk_r[None, :]
        cols = self.path[begin:, 1, None] + disk_c[None, :]
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        return bool(new[(rows * w + cols)[inside]].any())


@dataclass(frozen=True, slots=True)
class _Mode:
    """What the two modes do differently, over the padded `surface` the robot's centre moves on."""

    surface: npt.NDArray[np.uint8]  # padded; >= block_level: the centre may not be there
    block_level: int
    radius_cells: float  # the disk a blocked cell makes unusable
    region: str  # "the inflation", "the lethal region": for messages
    radius_text: str


def _paper_mode(
    raw: BoolGrid, cfg: PlannerConfig, robot: RobotConfig, grid: GridSpec, surfaces: CellSurfaces | None
) -> _Mode:
    """Algorithm 3's inflation by a disk over whole cells (`surfaces` are not the paper's)."""
    resolution = grid.resolution
    radius = inflation_radius_m(cfg, robot)
    inflated = inflate_padded(raw, radius / resolution)
    text = (
        f"{radius:.2f} m (circumscribed radius {robot.circumscribed_radius_m:.2f} m + "
        f"margin {cfg.margin_m:.2f} m)"
    )
    return _Mode(inflated.view(np.uint8), 1, radius / resolution, "inside the inflation", text)


def _cost_mode(
    raw: BoolGrid, cfg: PlannerConfig, robot: RobotConfig, grid: GridSpec, surfaces: CellSurfaces | None
) -> _Mode:
    resolution = grid.resolution
    table, reach = cost_mode.cost_table(cfg, robot, resolution)
    radius = cost_mode.lethal_radius_m(cfg, robot, resolution)
    text = (
        f"{radius:.2f} m (inscribed radius {robot.inscribed_radius_m:.2f} m + half a cell diagonal "
        f"{cost_mode.half_diagonal_m(resolution):.2f} m + margin {cfg.lethal_margin_m:.2f} m)"
    )
    if surfaces is None:
        surface = cost_mode.inflation_costs_padded(raw, table, reach)
    else:
        origin = (grid.origin_x, grid.origin_y)
        surface = cost_mode.surface_costs_padded(
            raw, surfaces, origin, config=cfg, robot=robot, resolution=resolution
        )
        text = (
            f"{robot.inscribed_radius_m + cfg.lethal_margin_m:.2f} m (inscribed radius "
            f"{robot.inscribed_radius_m:.2f} m + margin {cfg.lethal_margin_m:.2f} m) of where in their "
            f"cells the obstacles lie (or {radius:.2f} m of a cell's centre, where that is not known)"
        )
    region = "too near an obstacle (the robot would touch it, whatever its heading)"
    return _Mode(surface, cost_mode.LETHAL, radius / resolution, region, text)


def _mode(
    raw: BoolGrid, cfg: PlannerConfig, robot: RobotConfig, grid: GridSpec, surfaces: CellSurfaces | None
) -> _Mode:
    return (_cost_mode if cfg.mode == "cost" else _paper_mode)(raw, cfg, robot, grid, surfaces)


def _settings(
    classes: npt.NDArray[np.int8],
    grid: GridSpec | None,
    config: PlannerConfig | None,
    robot: RobotConfig | None,
) -> tuple[PlannerConfig, RobotConfig, npt.NDArray[np.int8], GridSpec]:
    """`plan`'s defaults filled in and its arguments checked."""
    cfg = config if config is not None else PlannerConfig()
    bot = robot if robot is not None else RobotConfig()
    cls = np.asarray(classes)
    if cls.ndim != 2:
        raise ValueError(f"classes must be a 2-D array, got shape {cls.shape}")
    g = grid if grid is not None else GridSpec(MapperConfig().resolution_m, cls.shape[1], cls.shape[0])
    if cls.shape != g.shape:
        raise ValueError(f"classes has shape {cls.shape}, the grid is {g.shape} (rows, cols)")
    return cfg, bot, cls, g


def _cell_of(grid: GridSpec, xy: Point, what: str) -> Cell:
    x, y = float(xy[0]), float(xy[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise OutsideGrid(f"{what} ({x}, {y}) is not a point", xy=(x, y), cell=(0, 0))
    cell = grid.world_to_cell(x, y)
    if not grid.contains(*cell):
        x1 = grid.origin_x + grid.width * grid.resolution
        y1 = grid.origin_y + grid.height * grid.resolution
        raise OutsideGrid(
            f"{what} ({x:.2f}, {y:.2f}) m is outside the map "
            f"(x in [{grid.origin_x:.2f}, {x1:.2f}), y in [{grid.origin_y:.2f}, {y1:.2f}) m)",
            xy=(x, y),
            cell=cell,
        )
    return cell


def _blockers(raw: BoolGrid, cell: Cell, disk: tuple[CellPath, CellPath]) -> tuple[Cell, ...]:
    """The blocked cells within the disk around `cell`."""
    rows = disk[0] + cell[0]
    cols = disk[1] + cell[1]
    inside = (rows >= 0) & (rows < raw.shape[0]) & (cols >= 0) & (cols < raw.shape[1])
    rows, cols = rows[inside], cols[inside]
    hit = raw[rows, cols]
    return tuple((int(r), int(c)) for r, c in zip(rows[hit], cols[hit], strict=True))


def _centres(grid: GridSpec, cells: npt.NDArray[np.floating] | CellPath) -> list[Point]:
    """World points of (fractional) cells: their centres, or a centred waypoint's shifted one."""
    xs, ys = grid.cell_centres(cells[:, 0], cells[:, 1])
    return list(zip(xs.tolist(), ys.tolist(), strict=True))


def plan(
    classes: npt.NDArray[np.int8],
    start: Point,
    goal: Point,
    *,
    grid: GridSpec | None = None,
    config: PlannerConfig | None = None,
    robot: RobotConfig | None = None,
    surfaces: CellSurfaces | None = None,
) -> Plan:
    """Plan from `start` to `goal` (world metres) over the mapper's `classes` (int8 `CellClass` array).

    `grid` places the array in the world (default: 15 cm cells, origin at (0, 0)); `config` holds the
    mode and the policies (default: `PlannerConfig()`), `robot` the footprint (default:
    `RobotConfig()`, the P3-DX). With `surfaces` (cost mode) the costs are measured from where in its
    cell each obstacle lies (`glassbot.planner.surfaces`), not from its square. Raises a `PlanError`
    subclass when there is no plan (see the module docstring).
    """
    cfg, bot, cls, g = _settings(classes, grid, config, robot)
    start_xy = (float(start[0]), float(start[1]))
    goal_xy = (float(goal[0]), float(goal[1]))
    s_cell = _cell_of(g, start_xy, "start")
    g_cell = _cell_of(g, goal_xy, "goal")

    raw = blocked_cells(cls, cfg)
    mode = _mode(raw, cfg, bot, g, surfaces)
    surface, level = mode.surface, mode.block_level
    disk = disk_offsets(mode.radius_cells)

    gr, gc = g_cell
    if raw[gr, gc]:
        raise GoalBlocked(
            f"goal ({goal_xy[0]:.2f}, {goal_xy[1]:.2f}) m is inside an obstacle: "
            f"cell {g_cell} is {why_blocked(int(cls[gr, gc]), cfg)}",
            xy=goal_xy,
            cell=g_cell,
            in_inflation=False,
            blockers=(g_cell,),
        )
    if surface[gr + 1, gc + 1] >= level:
        raise GoalBlocked(
            f"goal ({goal_xy[0]:.2f}, {goal_xy[1]:.2f}) m is {mode.region}: cell {g_cell} is "
            f"within {mode.radius_text} of a blocked cell",
            xy=goal_xy,
            cell=g_cell,
            in_inflation=True,
            blockers=_blockers(raw, g_cell, disk),
        )
    sr, sc = s_cell
    if raw[sr, sc]:
        raise StartBlocked(
            f"start ({start_xy[0]:.2f}, {start_xy[1]:.2f}) m is inside an obstacle: "
            f"cell {s_cell} is {why_blocked(int(cls[sr, sc]), cfg)}",
            xy=start_xy,
            cell=s_cell,
        )

    if cfg.mode == "cost":
        costs = least_costs_padded(surface, g_cell)
    else:
        costs = wavefront_padded(surface.view(np.bool_), g_cell)

    def unreachable(detail: str) -> Unreachable:
        return Unreachable(
            f"goal ({goal_xy[0]:.2f}, {goal_xy[1]:.2f}) m cannot be reached from start "
            f"({start_xy[0]:.2f}, {start_xy[1]:.2f}) m: {detail}",
            start=start_xy,
            goal=goal_xy,
        )

    escape: CellPath | None = None
    descent_start = s_cell
    if surface[sr + 1, sc + 1] >= level:
        escape, cut_off = escape_path(
            padded_blocked(raw), surface >= level, costs, s_cell, cfg.start_escape_m / g.resolution
        )
        if escape is None:
            if cut_off:
                raise unreachable("the free cells next to the start are cut off from the goal")
            raise StartBlocked(
                f"start ({start_xy[0]:.2f}, {start_xy[1]:.2f}) m is within {mode.radius_text} of a "
                f"blocked cell and no free cell is within planner.start_escape_m = "
                f"{cfg.start_escape_m:.2f} m",
                xy=start_xy,
                cell=s_cell,
            )
        descent_start = (int(escape[-1, 0]), int(escape[-1, 1]))
    elif costs[sr + 1, sc + 1] < 0:
        raise unreachable(f"no path through free cells keeps {mode.radius_text} from the obstacles")

    if cfg.mode == "cost":
        main = descend_costs_padded(costs, descent_start, surface)
        along = surface[main[:, 0] + 1, main[:, 1] + 1]
        doors = pinches(along, cost_mode.cost_at(cfg, bot, bot.circumscribed_radius_m + cfg.margin_m))
        kept = prune_indices(main, surface, doors, costs)
        pruned = main[kept]
        shift = centre_offsets(surface, main, kept)
    else:
        main = descend_padded(costs, descent_start, surface.view(np.bool_))
        pruned = prune_padded(main, surface)
        shift = np.zeros((pruned.shape[0], 2))
    if escape is not None:
        # The escape is where the robot's centre may not be, by design: its line of sight is over the
        # raw grid, and it is not centred.
        esc_pruned = prune_padded(escape, padded_blocked(raw))
        path = np.concatenate((escape[:-1], main))
        waypoint_cells = np.concatenate((esc_pruned[:-1], pruned))
        shift = np.concatenate((np.zeros((esc_pruned.shape[0] - 1, 2)), shift))
        escape_cells = escape.shape[0] - 1
    else:
        path, waypoint_cells, escape_cells = main, pruned, 0

    if waypoint_cells.shape[0] > 1:
        waypoints = _centres(g, waypoint_cells[1:] + shift[1:])
    else:
        waypoints = [goal_xy]
    waypoints[-1] = goal_xy  # the exact goal, not its cell's centre
    length = 0.0
    px, py = start_xy
    for x, y in waypoints:
        length += math.hypot(x - px, y - py)
        px, py = x, y

    return Plan(
        grid=g,
        start=start_xy,
        goal=goal_xy,
        path=path,
        escape_cells=escape_cells,
        waypoint_cells=waypoint_cells,
        waypoints=tuple(waypoints),
        length_m=length,
        costs=interior(costs),
        config=cfg,
        _surface=surface,
        _block_level=level,
        _table=blocking_table(cfg),
        _disk=disk,
        _planned=raw if surfaces is not None and cfg.mode == "cost" else np.zeros((0, 0), dtype=np.bool_),
        _priced=_priced(surfaces, cfg),
    )


def _priced(surfaces: CellSurfaces | None, cfg: PlannerConfig) -> npt.NDArray[np.bool_]:
    """The continuations a plan prices (flat; empty: none)."""
    if surfaces is None or surfaces.continuations is None or cfg.mode != "cost":
        return np.zeros(0, dtype=np.bool_)
    return surfaces.continuations


def approach_point(
    classes: npt.NDArray[np.int8],
    start: Point,
    goal: Point,
    *,
    grid: GridSpec | None = None,
    config: PlannerConfig | None = None,
    robot: RobotConfig | None = None,
    surfaces: CellSurfaces | None = None,
    min_gain_m: float | None = None,
) -> Point | None:
    """Where a robot at `start` may wait for a goal it cannot reach yet: the centre of the cell
    nearest `goal` that a path from `start` reaches and that keeps clear of the obstacles (no dearer
    than a cell the circumscribed radius + margin away from one; the paper mode: outside the
    inflation). None when there is no such cell at least `min_gain_m` (default
    ``planner.approach_gain_m``) nearer the goal than the start. A start where the robot's centre may
    not be (fresh obstacles mapped beside a robot held still) reaches from the nearest cell it may
    be in, as a plan's start escape leads it there (None when there is none within
    ``planner.start_escape_m``): in glass_room, seed 2, recorded, a robot 0.37 m from a glass
    room's corner got no approach and stood its whole ``plan_retry_s`` where it saw nothing new.
    Other arguments as `plan`'s; raises `OutsideGrid` for a start or goal off the map.
    """
    cfg, bot, cls, g = _settings(classes, grid, config, robot)
    start_xy = (float(start[0]), float(start[1]))
    goal_xy = (float(goal[0]), float(goal[1]))
    sr, sc = _cell_of(g, start_xy, "start")
    gr, gc = _cell_of(g, goal_xy, "goal")
    raw = blocked_cells(cls, cfg)
    mode = _mode(raw, cfg, bot, g, surfaces)
    surface, level = mode.surface, mode.block_level
    fr, fc = sr, sc  # where the search for the approach starts
    if surface[sr + 1, sc + 1] >= level:
        anywhere = np.zeros(surface.shape, dtype=np.int32)  # every cell out of the region will do
        escape, _ = escape_path(
            padded_blocked(raw), surface >= level, anywhere, (sr, sc), cfg.start_escape_m / g.resolution
        )
        if escape is None:
            return None
        fr, fc = int(escape[-1, 0]), int(escape[-1, 1])
    if cfg.mode == "cost":
        reached = interior(least_costs_padded(surface, (fr, fc))) >= 0
        clear = cost_mode.cost_at(cfg, bot, bot.circumscribed_radius_m + cfg.margin_m)
        reached &= interior(surface) <= clear
    else:
        reached = interior(wavefront_padded(surface.view(np.bool_), (fr, fc))) >= 0
    rows, cols = np.nonzero(reached)
    if rows.size == 0:
        return None
    d2 = (rows - gr) ** 2 + (cols - gc) ** 2
    k = int(np.argmin(d2))
    gain_cells = (cfg.approach_gain_m if min_gain_m is None else min_gain_m) / g.resolution
    if math.sqrt((sr - gr) ** 2 + (sc - gc) ** 2) - math.sqrt(float(d2[k])) < gain_cells:
        return None
    x, y = g.cell_centres(rows[k : k + 1], cols[k : k + 1])
    return float(x[0]), float(y[0])


__all__ = ["Plan", "Point", "approach_point", "plan"]
