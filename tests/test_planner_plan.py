"""`plan(classes, start, goal)` in the paper mode: the whole replan from cell classes to waypoints, and its
policies (tests/test_planner_cost.py has the cost mode)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from glassbot.config import PlannerConfig, RobotConfig
from glassbot.errors import GlassbotError
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.planner import GoalBlocked, OutsideGrid, Plan, StartBlocked, Unreachable, inflation_radius_m
from glassbot.planner import plan as plan_any_mode
from tests.planner_reference import inflated, touched_cells

RES = 0.15
FREE, OBST, CAND, UNKN = CellClass.FREE, CellClass.OBSTACLE, CellClass.CANDIDATE, CellClass.UNKNOWN


def paper(**changes: object) -> PlannerConfig:
    return PlannerConfig(mode="paper", **changes)  # type: ignore[arg-type]


def plan(
    classes: np.ndarray,
    start: tuple[float, float],
    goal: tuple[float, float],
    *,
    grid: GridSpec | None = None,
    config: PlannerConfig | None = None,
) -> Plan:
    """`plan` in the paper mode unless `config` says otherwise."""
    return plan_any_mode(classes, start, goal, grid=grid, config=config if config is not None else paper())


def two_rooms() -> tuple[np.ndarray, GridSpec]:
    """40 × 60 cells (6 m × 9 m, origin (-1, 2)): outer walls; a wall at column 30, door in rows 5–12."""
    classes = np.full((40, 60), FREE, dtype=np.int8)
    classes[[0, -1], :] = OBST
    classes[:, [0, -1]] = OBST
    classes[:, 30] = OBST
    classes[5:13, 30] = FREE
    return classes, GridSpec(RES, 60, 40, origin_x=-1.0, origin_y=2.0)


def xy(grid: GridSpec, cell: tuple[int, int]) -> tuple[float, float]:
    return grid.cell_to_world(*cell)


def check_plan(p: Plan, classes: np.ndarray, cfg: PlannerConfig) -> None:
    """What every plan promises, checked independently of the planner's own arrays."""
    g = p.grid
    raw = np.isin(classes, [OBST, CAND] if cfg.candidates_blocked else [OBST])
    if not cfg.unknown_free:
        raw |= classes == UNKN
    safe = ~inflated(raw, inflation_radius_m(cfg, RobotConfig()) / g.resolution)
    cells = p.cells
    assert cells[0] == g.world_to_cell(*p.start)
    assert cells[-1] == g.world_to_cell(*p.goal)
    for a, b in itertools.pairwise(cells):
        assert max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1
    assert all(safe[c] for c in cells[p.escape_cells :])
    assert not any(raw[c] for c in cells)
    assert p.waypoints[-1] == p.goal
    # The waypoints are cell centres of the pruned cells, and every segment between them is clear.
    pruned = [(int(r), int(c)) for r, c in p.waypoint_cells]
    assert [g.cell_to_world(*c) for c in pruned[1:-1]] == list(p.waypoints[:-1])
    for a, b in itertools.pairwise(pruned):
        assert not any(raw[c] for c in touched_cells(a, b))
        if cells.index(a) >= p.escape_cells:
            assert all(safe[c] for c in touched_cells(a, b))
    pts = [p.start, *p.waypoints]
    length = sum(math.dist(u, v) for u, v in itertools.pairwise(pts))
    assert p.length_m == pytest.approx(length)
    grid_length = sum(math.dist(xy(g, a), xy(g, b)) for a, b in itertools.pairwise(cells))
    ends = math.dist(p.start, xy(g, cells[0])) + math.dist(p.goal, xy(g, cells[-1]))
    assert p.length_m <= grid_length + ends + 1e-9


def test_a_plan_through_the_door() -> None:
    classes, grid = two_rooms()
    cfg = paper()
    start, goal = (0.0, 7.0), (6.5, 3.0)
    p = plan(classes, start, goal, grid=grid, config=cfg)
    check_plan(p, classes, cfg)
    door = {(r, 30) for r in range(5, 13)}
    assert door & set(p.cells)
    assert p.escape_cells == 0
    assert 1 < len(p.waypoints) < len(p.cells) // 4
    assert p.costs.shape == p.blocked.shape == classes.shape
    assert p.costs[grid.world_to_cell(*goal)] == 0
    assert not p.blocked_by(classes)


def test_candidates_block_only_when_configured() -> None:
    classes, grid = two_rooms()
    classes[13:39, 30] = CAND  # the wall below the door is glass nobody has confirmed
    start, goal = (0.0, 6.5), (6.5, 6.5)
    blocked_cfg = paper(candidates_blocked=True)
    around = plan(classes, start, goal, grid=grid, config=blocked_cfg)
    check_plan(around, classes, blocked_cfg)
    assert not any(classes[c] == CAND for c in around.cells)
    open_cfg = paper()  # the default: only confirmed obstacles block
    through = plan(classes, start, goal, grid=grid, config=open_cfg)
    check_plan(through, classes, open_cfg)
    assert any(classes[c] == CAND for c in through.cells)
    assert through.length_m < around.length_m - 1.0


def test_unknown_cells_are_free_unless_configured_otherwise() -> None:
    classes, grid = two_rooms()
    classes[1:39, 10:20] = UNKN  # a band nobody has seen yet, across the left room
    start, goal = (0.0, 5.0), (2.5, 5.0)
    p = plan(classes, start, goal, grid=grid)
    check_plan(p, classes, paper())
    assert any(classes[c] == UNKN for c in p.cells)
    with pytest.raises(
        Unreachable, match=r"goal \(2\.50, 5\.00\) m cannot be reached from start \(0\.00, 5\.00\) m"
    ):
        plan(classes, start, goal, grid=grid, config=paper(unknown_free=False))


def test_a_goal_inside_an_obstacle_is_an_error_that_says_where_and_why() -> None:
    classes, grid = two_rooms()
    wall = (3.6, 5.0)  # cell (20, 30)
    with pytest.raises(
        GoalBlocked, match=r"goal \(3\.60, 5\.00\) m is inside an obstacle: cell \(20, 30\)"
    ) as err:
        plan(classes, (0.0, 5.0), wall, grid=grid)
    assert "OBSTACLE" in str(err.value)
    assert not err.value.in_inflation
    assert isinstance(err.value, GlassbotError)
    classes[20, 30] = CAND
    with pytest.raises(GoalBlocked, match="candidates_blocked"):
        plan(classes, (0.0, 5.0), wall, grid=grid, config=paper(candidates_blocked=True))


def test_a_goal_in_the_inflation_is_an_error() -> None:
    classes, grid = two_rooms()
    near_wall = xy(grid, (20, 28))  # 2 cells = 0.30 m from the wall, inside 0.31 + 0.12 m
    with pytest.raises(
        GoalBlocked,
        match=r"inside the inflation.*within 0\.43 m \(circumscribed radius 0\.31 m \+ margin 0\.12 m",
    ) as err:
        plan(classes, (0.0, 5.0), near_wall, grid=grid)
    assert err.value.in_inflation
    assert err.value.cell == (20, 28)
    # 3 cells away is clear.
    plan(classes, (0.0, 5.0), xy(grid, (20, 27)), grid=grid)


def test_an_unreachable_goal_is_reported_as_such() -> None:
    classes, grid = two_rooms()
    classes[5:13, 30] = OBST  # close the door
    with pytest.raises(Unreachable, match="cannot be reached") as err:
        plan(classes, (0.0, 5.0), (6.5, 3.0), grid=grid)
    assert err.value.goal == (6.5, 3.0)
    # A door narrower than the robot is closed too.
    classes[8:11, 30] = FREE  # 0.45 m
    with pytest.raises(Unreachable):
        plan(classes, (0.0, 5.0), (6.5, 3.0), grid=grid)


def test_a_start_against_the_wall_escapes_to_the_nearest_free_cell() -> None:
    classes, grid = two_rooms()
    cfg = paper()
    start_cell = (20, 29)  # next to the middle wall, deep in its inflation
    start = xy(grid, start_cell)
    p = plan(classes, start, (0.5, 4.0), grid=grid, config=cfg)
    check_plan(p, classes, cfg)
    assert p.cells[0] == start_cell
    assert p.escape_cells == 2  # (20, 29) → (20, 28) → (20, 27), the first cell 3 away from the wall
    assert p.cells[p.escape_cells] == (20, 27)
    assert not p.blocked[p.cells[p.escape_cells]]
    # The escape does not count as "blocked" when the daemon checks the path.
    assert not p.blocked_by(classes)


def test_a_start_inside_an_obstacle_is_an_error() -> None:
    classes, grid = two_rooms()
    with pytest.raises(
        StartBlocked, match=r"start \(3\.60, 5\.00\) m is inside an obstacle: cell \(20, 30\)"
    ):
        plan(classes, (3.6, 5.0), (0.5, 4.0), grid=grid)


def test_a_start_boxed_in_beyond_the_escape_distance_is_an_error() -> None:
    classes = np.full((30, 30), OBST, dtype=np.int8)
    classes[10:26, 10:26] = FREE  # a room
    classes[2:10, 17:19] = FREE  # a slot 0.30 m wide into it: all of the slot is in the inflation
    grid = GridSpec(RES, 30, 30)
    start, goal = xy(grid, (3, 17)), xy(grid, (20, 20))
    # With 0.31 m of inflation (no margin) the nearest cell outside it is (11, 17), 8 cells = 1.2 m away.
    narrow = paper(margin_m=0.0)
    with pytest.raises(StartBlocked, match=r"no free cell is within planner\.start_escape_m = 0\.50 m"):
        plan(classes, start, goal, grid=grid, config=narrow)
    cfg = paper(margin_m=0.0, start_escape_m=1.2)
    p = plan(classes, start, goal, grid=grid, config=cfg)
    check_plan(p, classes, cfg)
    assert p.escape_cells == 8
    assert p.cells[8] == (11, 17)


def test_start_or_goal_outside_the_grid_is_an_error_that_says_so() -> None:
    classes, grid = two_rooms()
    with pytest.raises(
        OutsideGrid, match=r"goal \(20\.00, 3\.00\) m is outside the map \(x in \[-1\.00, 8\.00\)"
    ):
        plan(classes, (0.0, 5.0), (20.0, 3.0), grid=grid)
    with pytest.raises(OutsideGrid, match=r"start \(0\.00, 1\.00\) m is outside the map"):
        plan(classes, (0.0, 1.0), (0.5, 4.0), grid=grid)


def test_start_and_goal_in_one_cell() -> None:
    classes, grid = two_rooms()
    p = plan(classes, (-0.05, 5.01), (0.02, 5.05), grid=grid)  # both in cell (20, 6)
    assert p.cells == [(20, 6)]
    assert p.waypoints == ((0.02, 5.05),)
    assert p.length_m == pytest.approx(math.hypot(0.07, 0.04))


def test_blocked_by_sees_new_obstacles_on_or_near_the_path_only() -> None:
    classes, grid = two_rooms()
    p = plan(classes, (0.0, 7.0), (6.5, 3.0), grid=grid)
    k = len(p.cells) // 2
    r, c = p.cells[k]
    on_path = classes.copy()
    on_path[r, c] = OBST
    assert p.blocked_by(on_path)
    assert 0 <= p.first_blocked(on_path) <= k
    beside = classes.copy()
    beside[r + 2, c] = OBST  # 0.30 m from the path: inside the inflation
    assert p.blocked_by(beside)
    assert not p.blocked_by(beside, begin=len(p.cells))
    far = classes.copy()
    far[min(r + 8, 38), c] = OBST
    far[r, c + 8 if c < 30 else c - 8] = OBST
    assert not p.blocked_by(far)
    assert not p.blocked_by(far, begin=k)


def test_default_grid_is_15_cm_cells_at_the_origin() -> None:
    classes = np.full((24, 27), FREE, dtype=np.int8)  # the paper's 27 × 24-cell room
    p = plan(classes, (0.5, 0.5), (3.5, 3.0))
    assert p.grid == GridSpec(0.15, 27, 24)
    assert p.waypoints == ((3.5, 3.0),)
    assert p.cells[0] == (3, 3)
    assert p.cells[-1] == (20, 23)


def test_bad_classes_are_refused() -> None:
    classes, grid = two_rooms()
    classes[3, 3] = 7
    with pytest.raises(ValueError, match="not a CellClass"):
        plan(classes, (0.0, 5.0), (0.5, 4.0), grid=grid)
    with pytest.raises(ValueError, match=r"shape \(40, 59\)"):
        plan(classes[:, :59], (0.0, 5.0), (0.5, 4.0), grid=grid)


def test_classes_of_another_integer_type_are_checked_before_narrowing() -> None:
    classes, grid = two_rooms()
    wide = classes.astype(np.int64)
    assert (
        plan(wide, (0.0, 5.0), (0.5, 4.0), grid=grid).cells
        == plan(classes, (0.0, 5.0), (0.5, 4.0), grid=grid).cells
    )
    wide[3, 3] = 256 + int(FREE)  # would wrap to FREE as int8
    with pytest.raises(ValueError, match="not a CellClass"):
        plan(wide, (0.0, 5.0), (0.5, 4.0), grid=grid)
    with pytest.raises(ValueError, match="integer"):
        plan(classes.astype(np.float32), (0.0, 5.0), (0.5, 4.0), grid=grid)
