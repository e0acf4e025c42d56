"""The cost mode: cell costs around the P3-DX's footprint, the least-cost search, and the paths they make.

The costs and the least costs are checked against brute force and a textbook heapq Dijkstra
(tests/planner_reference.py); the doors are walls rasterised the way a mapper marks them (every cell
a wall's body reaches into is blocked), at offsets across a whole cell.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from glassbot.config import PlannerConfig, RobotConfig
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.planner import (
    LETHAL,
    GoalBlocked,
    Plan,
    StartBlocked,
    Unreachable,
    approach_point,
    inflation_costs,
    least_costs,
    lethal_radius_m,
    plan,
)
from glassbot.planner import dijkstra as planner_dijkstra
from tests import planner_reference as ref
from tests.planner_reference import random_grid, touched_cells

RES = 0.15
P3DX = RobotConfig()
COST = PlannerConfig()
FREE, OBST = CellClass.FREE, CellClass.OBSTACLE
WALL_Y = (3.0, 3.1)  # the wall with the door, 10 cm thick
TOL = 1e-9


def room(size_m: float = 6.0) -> tuple[np.ndarray, GridSpec]:
    n = round(size_m / RES)
    classes = np.full((n, n), FREE, dtype=np.int8)
    classes[[0, -1], :] = OBST
    classes[:, [0, -1]] = OBST
    return classes, GridSpec(RES, n, n)


def mark_box(classes: np.ndarray, x0: float, x1: float, y0: float, y1: float) -> None:
    """Block every cell whose square reaches into the box's interior (as a mapper marks a wall)."""
    rows, cols = classes.shape
    for r, c in itertools.product(range(rows), range(cols)):
        inside_x = c * RES < x1 - TOL and (c + 1) * RES > x0 + TOL
        if inside_x and r * RES < y1 - TOL and (r + 1) * RES > y0 + TOL:
            classes[r, c] = OBST


def door(width: float, offset: float) -> tuple[np.ndarray, GridSpec, float, float]:
    """A room with a wall across it at y 3.0-3.1 m and a door of `width` whose left jamb is `offset`
    past a cell boundary; returns the classes, the grid and the jambs' x."""
    classes, grid = room()
    a = 2.7 + offset
    b = a + width
    mark_box(classes, 0.0, a, *WALL_Y)
    mark_box(classes, b, 6.0, *WALL_Y)
    return classes, grid, a, b


def crossing_x(p: Plan, y: float) -> float:
    """Where the polyline start → waypoints crosses the line at `y`."""
    pts = [p.start, *p.waypoints]
    for (x0, y0), (x1, y1) in itertools.pairwise(pts):
        if (y0 - y) * (y1 - y) <= 0 and y0 != y1:
            return x0 + (x1 - x0) * (y - y0) / (y1 - y0)
    raise AssertionError(f"the path does not cross y = {y}")


def mapped_opening(classes: np.ndarray, grid: GridSpec, y: float) -> tuple[float, float]:
    """The free run of the door row as the grid shows it: (left edge, right edge) in metres."""
    row = grid.world_to_cell(0.0, y)[0]
    free = np.flatnonzero(classes[row] == FREE)
    return float(free.min() * RES), float((free.max() + 1) * RES)


OFFSETS = [round(0.015 * k, 3) for k in range(10)]  # across a whole 15 cm cell


def test_the_p3dx_footprint_and_its_radii() -> None:
    assert (P3DX.length_m, P3DX.width_m, P3DX.front_m) == (0.455, 0.381, 0.210)
    assert P3DX.rear_m == pytest.approx(0.245)
    assert P3DX.inscribed_radius_m == pytest.approx(0.1905)
    assert P3DX.circumscribed_radius_m == pytest.approx(math.hypot(0.245, 0.1905))
    # Inscribed radius + half a 15 cm cell's diagonal: just under two cells.
    assert lethal_radius_m(COST, P3DX, RES) == pytest.approx(0.1905 + 0.15 * math.sqrt(2) / 2)
    assert lethal_radius_m(COST, P3DX, RES) < 2 * RES


def test_a_blocked_cell_is_lethal_in_its_3_by_3_block_and_dear_beyond() -> None:
    blocked = np.zeros((15, 15), dtype=np.bool_)
    blocked[7, 7] = True
    costs = inflation_costs(blocked, COST, P3DX, RES)
    assert costs[7, 7] == 254
    assert (costs[6:9, 6:9] >= LETHAL).all()
    assert costs[7, 9] < LETHAL and costs[9, 7] < LETHAL  # two cells away: the robot fits
    # The cost falls with distance, and is 0 beyond the inflation radius (0.55 m + half a diagonal).
    along = [int(costs[7, 7 + k]) for k in range(2, 8)]
    assert along == sorted(along, reverse=True)
    assert along[0] > 200 and along[-1] == 0
    # At the circumscribed radius (surface distance) Nav2's formula: 252 exp(-10 (0.3104 - 0.1905)).
    assert ref.cell_costs(blocked, RES, P3DX.inscribed_radius_m)[7, 10] == costs[7, 10]


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    h=st.integers(1, 20),
    w=st.integers(1, 20),
    density=st.floats(0.0, 0.3),
    resolution=st.sampled_from([0.05, 0.10, 0.15]),
    width=st.sampled_from([0.381, 0.425, 0.6]),
)
def test_cell_costs_equal_brute_force_distances(  # noqa: PLR0917 (hypothesis)
    seed: int, h: int, w: int, density: float, resolution: float, width: float
) -> None:
    blocked = random_grid(seed, (h, w), density)
    robot = RobotConfig(width_m=width)
    got = inflation_costs(blocked, COST, robot, resolution).astype(np.int32)
    want = ref.cell_costs(blocked, resolution, robot.inscribed_radius_m)
    np.testing.assert_array_equal(got, want)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), h=st.integers(1, 16), w=st.integers(1, 16), data=st.data())
def test_least_costs_equal_a_textbook_dijkstra(seed: int, h: int, w: int, data: st.DataObject) -> None:
    rng = np.random.default_rng(seed)
    costs = rng.integers(0, 253, (h, w)).astype(np.uint8)
    costs[rng.random((h, w)) < 0.2] = LETHAL
    free = np.argwhere(costs < LETHAL)
    if free.size == 0:
        return
    goal = tuple(int(v) for v in free[data.draw(st.integers(0, len(free) - 1))])
    np.testing.assert_array_equal(least_costs(costs, goal), ref.least_costs(costs, goal))
    assert (planner_dijkstra.NEUTRAL, planner_dijkstra.STRAIGHT, planner_dijkstra.DIAGONAL) == (
        ref.NEUTRAL,
        ref.STRAIGHT,
        ref.DIAGONAL,
    )


def _step_costs(p: Plan) -> int:
    cells = p.cells
    cc = p.cell_costs
    assert cc is not None
    total = 0
    for a, b in itertools.pairwise(cells):
        step = ref.DIAGONAL if a[0] != b[0] and a[1] != b[1] else ref.STRAIGHT
        total += step * (ref.NEUTRAL + int(cc[b]))
    return total


@pytest.mark.parametrize("offset", OFFSETS)
def test_a_080_m_door_is_passable_at_any_offset_and_crossed_down_its_middle(offset: float) -> None:
    classes, grid, a, b = door(0.80, offset)
    p = plan(classes, ((a + b) / 2 - 0.8, 1.0), ((a + b) / 2 + 0.6, 5.0), grid=grid, config=COST)
    # The descent is a least-cost path: its steps add up to the start's least cost.
    assert _step_costs(p) == p.costs[p.cells[0]]
    y_mid = sum(WALL_Y) / 2
    x = crossing_x(p, y_mid)
    left, right = mapped_opening(classes, grid, y_mid)
    # Down the middle of the opening the map shows, to the millimetre ...
    assert abs(x - (left + right) / 2) < 0.001
    # ... which is within a third of a cell of the true middle (the jambs are known to a cell).
    assert abs(x - (a + b) / 2) <= RES / 3 + 1e-6
    # Centred, the robot's body clears both jambs.
    assert min(x - a, b - x) > P3DX.inscribed_radius_m + 0.1


@pytest.mark.parametrize("offset", OFFSETS)
def test_a_060_m_gap_passes_only_down_the_middle_and_a_040_m_one_never(offset: float) -> None:
    classes, grid, a, b = door(0.60, offset)
    start, goal = ((a + b) / 2 - 0.8, 1.0), ((a + b) / 2 + 0.6, 5.0)
    p = plan(classes, start, goal, grid=grid, config=COST)
    y_mid = sum(WALL_Y) / 2
    left, right = mapped_opening(classes, grid, y_mid)
    x = crossing_x(p, y_mid)
    assert abs(x - (left + right) / 2) < 0.001
    # 0.60 - 0.381 m leaves 11 cm a side: the robot fits, and passes no closer than 3.4 cm.
    assert min(x - a, b - x) > P3DX.inscribed_radius_m + 0.034
    narrow, grid, a, b = door(0.40, offset)
    with pytest.raises(Unreachable):
        plan(narrow, ((a + b) / 2 - 0.8, 1.0), ((a + b) / 2 + 0.6, 5.0), grid=grid, config=COST)


def test_the_paper_mode_closes_the_080_m_door_at_some_offsets() -> None:
    closed = []
    for offset in OFFSETS:
        classes, grid, a, _ = door(0.80, offset)
        try:
            plan(classes, (a + 0.4, 1.0), (a + 0.4, 5.0), grid=grid, config=PlannerConfig(mode="paper"))
        except Unreachable:
            closed.append(offset)
    assert 0 < len(closed) < len(OFFSETS)


def _distance_to_box(x: float, y: float, box: tuple[float, float, float, float]) -> float:
    x0, x1, y0, y1 = box
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def test_in_an_open_room_the_path_keeps_the_circumscribed_radius_from_a_pillar() -> None:
    classes, grid = room()
    pillar = (2.7, 3.3, 2.7, 3.3)
    mark_box(classes, *pillar)
    p = plan(classes, (1.0, 3.0), (5.0, 3.0), grid=grid, config=COST)
    pts = [p.start, *p.waypoints]
    samples = [
        (x0 + t * (x1 - x0), y0 + t * (y1 - y0))
        for (x0, y0), (x1, y1) in itertools.pairwise(pts)
        for t in np.linspace(0.0, 1.0, 50)
    ]
    clearance = min(_distance_to_box(x, y, pillar) for x, y in samples)
    assert clearance >= P3DX.circumscribed_radius_m
    # Where there is room it goes round outside the cost band altogether (0.55 m from the pillar's
    # cells), a detour of a fifth.
    assert clearance >= COST.inflation_radius_m
    assert p.length_m < 4.0 * 1.2
    # The paper mode's straight shortcut hugs its inflation instead.
    paper = plan(classes, (1.0, 3.0), (5.0, 3.0), grid=grid, config=PlannerConfig(mode="paper"))
    assert paper.length_m < p.length_m


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), density=st.floats(0.0, 0.08), data=st.data())
def test_shortcuts_cut_no_corner_into_dearer_cells_and_the_robot_fits_everywhere(
    seed: int, density: float, data: st.DataObject
) -> None:
    classes = np.where(random_grid(seed, (24, 24), density), OBST, FREE).astype(np.int8)
    grid = GridSpec(RES, 24, 24)
    costs = inflation_costs(classes == OBST, COST, P3DX, RES)
    free = np.argwhere(costs < LETHAL)
    if len(free) < 2:
        return
    s = tuple(int(v) for v in free[data.draw(st.integers(0, len(free) - 1))])
    g = tuple(int(v) for v in free[data.draw(st.integers(0, len(free) - 1))])
    try:
        p = plan(classes, grid.cell_to_world(*s), grid.cell_to_world(*g), grid=grid, config=COST)
    except Unreachable:
        return
    cells = p.cells
    kept = [(int(r), int(c)) for r, c in p.waypoint_cells]
    for u, v in itertools.pairwise(kept):
        between = cells[cells.index(u) : cells.index(v) + 1]
        touched = max(int(costs[c]) for c in touched_cells(u, v))
        assert touched < LETHAL
        if len(between) > 2:  # a shortcut: no dearer than what the grid path touched
            path_touched = set().union(*(touched_cells(p, q) for p, q in itertools.pairwise(between)))
            assert touched <= max(int(costs[c]) for c in path_touched)
    # Every waypoint (centred or not) keeps the inscribed radius from every blocked square.
    blocked = np.argwhere(classes == OBST)
    for x, y in p.waypoints[:-1]:
        cx, cy = (x - grid.origin_x) / RES - 0.5, (y - grid.origin_y) / RES - 0.5  # in cells
        nearest = min(
            (_distance_to_box(cx, cy, (bc - 0.5, bc + 0.5, br - 0.5, br + 0.5)) for br, bc in blocked),
            default=math.inf,
        )
        assert nearest * RES >= P3DX.inscribed_radius_m


def test_the_goal_may_be_in_the_cost_band_but_not_where_the_robot_touches() -> None:
    classes, grid = room()
    classes[20, :] = OBST  # a wall across the room at row 20 (y 3.00-3.15)
    fine = grid.cell_to_world(18, 20)  # 2 cells from the wall: dear, not lethal
    p = plan(classes, (3.0, 1.0), fine, grid=grid, config=COST)
    cc = p.cell_costs
    assert cc is not None and 0 < cc[18, 20] < LETHAL
    lethal = r"too near an obstacle.*within 0\.30 m .*inscribed radius 0\.19 m"
    with pytest.raises(GoalBlocked, match=lethal) as err:
        plan(classes, (3.0, 1.0), grid.cell_to_world(19, 20), grid=grid, config=COST)
    assert err.value.in_inflation
    assert (20, 20) in err.value.blockers and all(c[0] == 20 for c in err.value.blockers)
    with pytest.raises(GoalBlocked, match="inside an obstacle") as err:
        plan(classes, (3.0, 1.0), grid.cell_to_world(20, 20), grid=grid, config=COST)
    assert err.value.blockers == ((20, 20),)


def test_a_start_where_the_robot_touches_escapes_and_one_in_a_wall_is_refused() -> None:
    classes, grid = room()
    classes[20, :] = OBST
    p = plan(classes, grid.cell_to_world(19, 20), (3.0, 1.0), grid=grid, config=COST)
    assert p.escape_cells == 1 and p.cells[1] == (18, 20)
    with pytest.raises(StartBlocked, match="inside an obstacle"):
        plan(classes, grid.cell_to_world(20, 20), (3.0, 1.0), grid=grid, config=COST)


def test_blocked_by_sees_obstacles_where_the_robot_would_touch_them_only() -> None:
    classes, grid = room()
    p = plan(classes, (1.0, 3.0), (5.0, 3.0), grid=grid, config=COST)
    r, c = p.cells[len(p.cells) // 2]
    beside = classes.copy()
    beside[r + 1, c] = OBST  # 0.15 m from the path: lethal there
    assert p.blocked_by(beside)
    near = classes.copy()
    near[r + 2, c] = OBST  # 0.30 m: dear, not lethal; replanning is for blocked paths only
    assert not p.blocked_by(near)


def _sealed_goal() -> tuple[np.ndarray, GridSpec, tuple[float, float], tuple[float, float]]:
    """The door room with its door shut: the start south of the wall, the goal 1.5 m north of it."""
    classes, grid = room()
    mark_box(classes, 0.0, 6.0, *WALL_Y)
    return classes, grid, (3.0, 1.0), (3.0, 4.6)


@pytest.mark.parametrize("mode", ["cost", "paper"])
def test_a_goal_cut_off_is_approached_to_the_nearest_point_clear_of_the_wall(mode: str) -> None:
    classes, grid, start, goal = _sealed_goal()
    cfg = PlannerConfig(mode=mode)  # type: ignore[arg-type]
    with pytest.raises(Unreachable):
        plan(classes, start, goal, grid=grid, config=cfg)
    point = approach_point(classes, start, goal, grid=grid, config=cfg)
    assert point is not None
    x, y = point
    # Straight towards the goal, as near the wall as keeps the robot's whole turning circle off it.
    assert x == pytest.approx(goal[0], abs=RES)
    clearance = WALL_Y[0] - y
    assert P3DX.circumscribed_radius_m <= clearance <= P3DX.circumscribed_radius_m + COST.margin_m + 2 * RES
    # ... and the robot can be sent there.
    p = plan(classes, start, point, grid=grid, config=cfg)
    assert p.waypoints[-1] == point


@pytest.mark.parametrize("mode", ["cost", "paper"])
def test_a_robot_held_where_its_centre_may_not_be_still_approaches_a_goal_cut_off(mode: str) -> None:
    # Fresh obstacles beside a robot held still (the south wall, 0.1 m from its centre, inside its
    # lethal region): it waits nearer the goal, led out as a plan's start escape leads it.
    classes, grid, _, goal = _sealed_goal()
    cfg = PlannerConfig(mode=mode)  # type: ignore[arg-type]
    pressed = (1.5, RES + 0.1)
    with pytest.raises(Unreachable):
        plan(classes, pressed, goal, grid=grid, config=cfg)
    point = approach_point(classes, pressed, goal, grid=grid, config=cfg)
    assert point is not None
    assert math.dist(point, goal) < math.dist(pressed, goal) - cfg.approach_gain_m
    assert WALL_Y[0] - point[1] >= P3DX.circumscribed_radius_m  # clear of the wall it waits at
    p = plan(classes, pressed, point, grid=grid, config=cfg)
    assert p.escape_cells > 0 and p.waypoints[-1] == point


def test_no_approach_when_the_robot_already_stands_as_near_as_it_may() -> None:
    classes, grid, _, goal = _sealed_goal()
    near = approach_point(classes, (3.0, 1.0), goal, grid=grid)
    assert near is not None
    assert approach_point(classes, near, goal, grid=grid) is None
    # Less than planner.approach_gain_m to gain is no approach either.
    just_short = (near[0], near[1] - 0.3)
    assert approach_point(classes, just_short, goal, grid=grid) is None
    assert approach_point(classes, just_short, goal, grid=grid, config=PlannerConfig(approach_gain_m=0.2))
