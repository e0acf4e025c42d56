"""Planning on where in their cells the obstacles lie (glassbot/planner/surfaces.py).

The obstacles' positions come the way the daemon gets them: points on the world's surfaces (as a
scan's echoes would lie) fed into the matcher's echo statistics (localization/field.py), and the
cells the world's surfaces pass through blocked, as a mapper marks them.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from glassbot.config import Config, PlannerConfig, RobotConfig
from glassbot.mapper.geometry import sensor_pose
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapper.mapset import load_map, save_map
from glassbot.mapper.mirror import sub_bit
from glassbot.mapping_pipeline import MapPipeline
from glassbot.planner import LETHAL, Unreachable, plan
from glassbot.planner import surfaces as sf
from glassbot.planner.costs import inflation_costs, surface_costs_padded
from glassbot.planner.surfaces import CellSurfaces
from glassbot.sim.laser import LMS100_ANGLE_INCREMENT, LMS100_ANGLE_MIN, LaserModel
from glassbot.sim.world import World
from glassbot.types import LaserScan, Odometry, Pose2D

ROBOT = RobotConfig()
COST = PlannerConfig()
MARGIN = PlannerConfig().surface_margin_m
DOOR = 0.80


def rotated(x: float, y: float, angle_deg: float) -> list[float]:
    a = math.radians(angle_deg)
    return [x * math.cos(a) - y * math.sin(a), x * math.sin(a) + y * math.cos(a)]


def door_world(angle_deg: float) -> World:
    """A 10 cm wall across a 6 m × 6 m room, at `angle_deg` to the grid, with a 0.80 m door between
    two 5 cm jambs; the start and the goal 1.2 m either side of the door."""

    def pt(x: float, y: float) -> list[float]:
        return rotated(x, y, angle_deg)

    half = DOOR / 2.0
    jamb = 0.05
    room = [pt(-3.0, -3.0), pt(3.0, -3.0), pt(3.0, 3.0), pt(-3.0, 3.0)]
    end = half + jamb
    wall = [
        {"points": [pt(-3.0, -0.05), pt(-end, -0.05), pt(-end, 0.05), pt(-3.0, 0.05)], "closed": True},
        {"points": [pt(end, -0.05), pt(3.0, -0.05), pt(3.0, 0.05), pt(end, 0.05)], "closed": True},
    ]
    jambs = [
        {"center": pt(s * (half + jamb / 2.0), 0.0), "size": [jamb, 0.1], "angle_deg": angle_deg}
        for s in (-1.0, 1.0)
    ]
    start, goal = pt(0.0, -1.2), pt(0.0, 1.2)
    return World.from_mapping(
        {
            "version": 1,
            "name": "door",
            "walls": [{"points": room, "closed": True}, *wall],
            "posts": jambs,
            "start": {"x": start[0], "y": start[1], "theta_deg": angle_deg + 90.0},
            "goals": {"beyond": {"x": goal[0], "y": goal[1], "theta_deg": 0.0}},
        }
    )


def grid_over(w: World, shift: float) -> GridSpec:
    x0, y0, x1, y1 = w.bounds()
    ox, oy = x0 - 0.5 - shift, y0 - 0.5 - shift
    return GridSpec(0.15, math.ceil((x1 - ox + 0.5) / 0.15), math.ceil((y1 - oy + 0.5) / 0.15), ox, oy)


def echo_masks(grid: GridSpec, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Per flat cell, the sub-squares that the echoes at (xs, ys) fall in (as the mapper marks them)."""
    masks = np.zeros(grid.width * grid.height, dtype=np.uint16)
    for x, y in zip(xs, ys, strict=True):
        r, c = grid.world_to_cell(float(x), float(y))
        if grid.contains(r, c):
            masks[r * grid.width + c] |= sub_bit(
                float(x), float(y), grid.origin_x, grid.origin_y, grid.resolution
            )
    return masks


def mapped(w: World, grid: GridSpec) -> tuple[np.ndarray, CellSurfaces]:
    """The world's cells as a mapper blocks them, and the sub-squares echoes from its surfaces fill."""
    occupied = w.rasterize(grid).occupied
    classes = np.where(occupied, np.int8(CellClass.OBSTACLE), np.int8(CellClass.FREE)).astype(np.int8)
    s = w.segments
    xs, ys = [], []
    for ax, ay, bx, by in zip(s.ax, s.ay, s.bx, s.by, strict=True):
        t = np.linspace(0.0, 1.0, max(2, math.ceil(math.hypot(bx - ax, by - ay) / 0.01)))
        xs.append(ax + t * (bx - ax))
        ys.append(ay + t * (by - ay))
    masks = echo_masks(grid, np.concatenate(xs), np.concatenate(ys))
    return classes, sf.build(grid, masks, np.zeros(0, np.int64), panes=[], margin_m=MARGIN)


def plan_costs(blocked: np.ndarray, grid: GridSpec, surfaces: CellSurfaces | None) -> np.ndarray:
    if surfaces is None:
        return inflation_costs(blocked, COST, ROBOT, grid.resolution)
    origin = (grid.origin_x, grid.origin_y)
    return surface_costs_padded(
        blocked, surfaces, origin, config=COST, robot=ROBOT, resolution=grid.resolution
    )[1:-1, 1:-1]


def touches(w: World, start: tuple[float, float], waypoints: tuple[tuple[float, float], ...]) -> bool:
    """Whether the robot, driven straight from waypoint to waypoint facing its way, touches anything."""
    for (x0, y0), (x1, y1) in zip([start, *waypoints[:-1]], waypoints, strict=True):
        heading = math.atan2(y1 - y0, x1 - x0)
        n = max(2, math.ceil(math.hypot(x1 - x0, y1 - y0) / 0.02) + 1)
        for x, y in zip(np.linspace(x0, x1, n), np.linspace(y0, y1, n), strict=True):
            if w.footprint_collides(Pose2D(float(x), float(y), heading), ROBOT):
                return True
    return False


def test_a_door_at_45_degrees_to_the_grid_passes_where_the_obstacles_positions_are_known() -> None:
    w = door_world(45.0)
    start, goal = (w.start.x, w.start.y), (w.goals["beyond"].x, w.goals["beyond"].y)
    refused = 0
    for shift in np.arange(0.0, 0.15, 0.025):
        grid = grid_over(w, float(shift))
        classes, surfaces = mapped(w, grid)
        try:
            plan(classes, start, goal, grid=grid, config=COST)
        except Unreachable:
            refused += 1  # the squares close the door at this offset
        p = plan(classes, start, goal, grid=grid, config=COST, surfaces=surfaces)
        assert p.length_m < 3.0, f"offset {shift:.3f}: round the wall instead of through the door"
        assert not touches(w, start, p.waypoints), f"offset {shift:.3f}: the robot touches a jamb"
        assert not p.blocked_by(classes), "a path through the door is its own obstacle"
    assert refused > 0, "the squares alone should close a 45° door at some offsets (docs/planner.md)"


@pytest.mark.parametrize("angle", [0.0, 30.0])
def test_surfaces_never_let_the_robot_touch_a_wall_it_passes(angle: float) -> None:
    w = door_world(angle)
    grid = grid_over(w, 0.05)
    classes, surfaces = mapped(w, grid)
    goal = rotated(-2.0, 0.6, angle)  # through the door, then along the wall's far side
    p = plan(classes, (w.start.x, w.start.y), (goal[0], goal[1]), grid=grid, config=COST, surfaces=surfaces)
    assert not touches(w, (w.start.x, w.start.y), p.waypoints)


def test_an_obstacle_is_the_sub_squares_its_echoes_fell_in() -> None:
    grid = GridSpec(0.15, 20, 20, 0.0, 0.0)
    wall = 10 * grid.width + 6  # x 0.90-1.05, y 1.50-1.65
    masks = echo_masks(grid, np.linspace(0.91, 1.04, 20), np.full(20, 1.52))  # a wall along y = 1.52
    s = sf.build(grid, masks, np.zeros(0, np.int64), panes=[], margin_m=0.0)
    assert s.known[wall] and s.known.sum() == 1
    squares = s.sub_squares(grid, wall)
    assert len(squares) == sf.SUB  # one row of them, all along the cell
    assert all(y0 == pytest.approx(1.50) and y1 == pytest.approx(1.5375) for _, y0, _, y1 in squares)
    # The diagonal neighbour above is lethal on squares (its centre 0.212 m from the wall cell's, less
    # half a diagonal), not where the echoes are: 0.202 m from their sub-squares. The one straight above
    # is 0.1875 m from them: under the inscribed radius either way.
    blocked = np.zeros(grid.shape, dtype=np.bool_)
    blocked.reshape(-1)[wall] = True
    costs = plan_costs(blocked, grid, s)
    plain = plan_costs(blocked, grid, None)
    assert plain[11, 7] == LETHAL and costs[11, 7] < LETHAL
    assert plain[11, 6] == LETHAL and costs[11, 6] == LETHAL
    assert (costs <= plain).all()  # never dearer than on squares


def test_a_pane_cell_lies_on_its_pane_and_a_corner_of_two_panes_keeps_its_square() -> None:
    grid = GridSpec(0.15, 20, 20, 0.0, 0.0)
    panes = [((0.3, 1.0), (1.5, 1.0)), ((1.5, 1.0), (1.5, 2.5))]
    on_pane = grid.width * 6 + 4  # row of y = 0.9-1.05, the first pane crosses it
    corner = grid.width * 6 + 10  # both panes
    masks = np.full(grid.width * grid.height, 1, np.uint16)  # echoes in every cell's first sub-square
    s = sf.build(grid, masks, np.array([on_pane, corner]), panes=panes, margin_m=0.0)
    assert s.known[on_pane] and not s.known[corner]  # a pane cell is its pane, never its echoes
    assert s.y0[on_pane] == pytest.approx(1.0) and s.y1[on_pane] == pytest.approx(1.0)
    assert s.mask[on_pane] == 0 and s.mask[corner] == 0


def jamb_and_pane() -> tuple[MapPipeline, GridSpec]:
    """The robot driven along y = 0.6 past a 5 cm jamb at (2.0, 1.0) and along a clean pane on y = 0.2,
    both within D_min, mapped by the daemon's pipeline from the simulated LMS100 (ranges and RSSI)."""
    w = World.from_mapping(
        {
            "version": 1,
            "name": "jamb and pane",
            "walls": [{"points": [[-1.0, -1.5], [5.0, -1.5], [5.0, 3.0], [-1.0, 3.0]], "closed": True}],
            "segments": [{"from": [1.0, 0.2], "to": [3.2, 0.2], "material": "glass", "thickness": 0.01}],
            "posts": [{"center": [2.0, 1.0], "size": [0.05, 0.05]}],
            "start": {"x": 1.0, "y": 0.6, "theta_deg": 0},
        }
    )
    cfg = Config()
    grid = GridSpec(0.15, 50, 40, -1.525, -1.525)
    p = MapPipeline(cfg, grid)
    laser = LaserModel(np.random.default_rng(5))
    for i in range(200):  # 1.0 -> 3.0 m at 0.25 m/s, 25 scans a second
        robot = Pose2D(1.0 + 0.01 * i, 0.6, 0.0)
        p.add_odometry(1, Odometry(robot, 0.25, 0.0, i * 0.04))
        r = laser.scan(w, sensor_pose(robot, cfg.lidar.mount))
        p.update(LaserScan(r.ranges, LMS100_ANGLE_MIN, LMS100_ANGLE_INCREMENT, i * 0.04, r.rssi))
    return p, grid


def test_a_jamb_passed_close_keeps_where_its_echoes_fell_and_a_pane_passed_close_its_squares() -> None:
    # The jamb echoes from every direction the robot passed it and keeps the sub-squares of its
    # echoes, so a doorway beside it stays as wide as it is; the pane echoes only near its normal,
    # may go on unseen beyond where it echoed, and keeps its squares.
    p, grid = jamb_and_pane()
    near = {int(k) for k in p.near.blocked}
    jamb = grid.width * grid.world_to_cell(2.0, 0.975)[0] + grid.world_to_cell(2.0, 0.975)[1]
    pane = [grid.width * r + c for r, c in (grid.world_to_cell(x, 0.2) for x in np.arange(1.5, 2.9, 0.15))]
    assert jamb in near and len(near.intersection(pane)) >= 5
    surfaces = p.surfaces(np.zeros(grid.shape, dtype=np.bool_), MARGIN)
    assert surfaces is not None
    assert surfaces.mask[jamb] != 0 and surfaces.mask[jamb] != 0xFFFF
    assert all(surfaces.mask[k] == 0 for k in near.intersection(pane))


def test_a_daemon_restarted_on_the_saved_map_knows_where_its_obstacles_lie_as_before(tmp_path: Path) -> None:
    # Where in their cells the obstacles lie, and which of them are specular (RSSI), survive a map
    # save: a restart on it plans the jamb as the live daemon did, not as whole squares.
    p, grid = jamb_and_pane()
    classes, layers = p.snapshot()
    save_map(tmp_path / "floor", grid, classes, layers, False)
    restarted = MapPipeline(Config(), grid)
    restarted.resume(load_map(tmp_path / "floor.yaml"), None)
    blocked = np.zeros(grid.shape, dtype=np.bool_)
    live, back = p.surfaces(blocked, MARGIN), restarted.surfaces(blocked, MARGIN)
    assert live is not None and back is not None
    assert np.count_nonzero(live.mask) > 20 and np.array_equal(back.mask, live.mask)


def screen_world(pane: bool) -> World:
    """A 6 m × 6 m room split at y = 0: a wall west of a 1 m door (x -0.5..0.5) and, with `pane`, a
    frameless pane east of it, to the east wall."""
    segments = [{"from": [0.5, 0.0], "to": [3.0, 0.0], "material": "glass", "thickness": 0.012}]
    return World.from_mapping(
        {
            "version": 1,
            "name": "screen",
            "walls": [
                {"points": [[-3.0, -3.0], [3.0, -3.0], [3.0, 3.0], [-3.0, 3.0]], "closed": True},
                {"points": [[-3.0, -0.05], [-0.5, -0.05], [-0.5, 0.05], [-3.0, 0.05]], "closed": True},
            ],
            "segments": segments if pane else [],
            "start": {"x": 2.5, "y": -0.6, "theta_deg": 180.0},
        }
    )


def test_where_a_glass_screen_may_go_on_past_its_door_the_path_keeps_off_it_but_may_cross() -> None:
    # The map knows the wall west of the door, not the pane east of it (it mirrors nothing the robot
    # sees: the vestibule, docs/glass.md). The straight way from the start (south-east) to the goal
    # (north-west) crosses that pane. Told where the screen may go on (`continuations`: its line from
    # the door for 2 m), the path goes through the middle of the door and the robot touches nothing.
    truth, known = screen_world(pane=True), screen_world(pane=False)
    grid = grid_over(truth, 0.0)
    classes, surfaces = mapped(known, grid)
    start, goal = (2.5, -0.6), (-2.5, 1.0)
    unaware = plan(classes, start, goal, grid=grid, config=COST, surfaces=surfaces)
    assert touches(truth, start, unaware.waypoints), "the unseen pane lies across the straight way"
    on_line = np.zeros(grid.shape, dtype=np.bool_)
    for x in np.arange(0.55, 2.5, 0.05):
        on_line[grid.world_to_cell(float(x), 0.0)] = True
    told = dataclasses.replace(surfaces, continuations=on_line.reshape(-1))
    p = plan(classes, start, goal, grid=grid, config=COST, surfaces=told)
    assert not touches(truth, start, p.waypoints)
    # Told later, the daemon replans: the path it drives runs through where the screen may go on.
    assert unaware.repriced_by(on_line) and not p.repriced_by(on_line)
    path = [start, *p.waypoints]
    crossing = next(
        x0 + (x1 - x0) * (0.0 - y0) / (y1 - y0)
        for (x0, y0), (x1, y1) in itertools.pairwise(path)
        if y0 < 0.0 <= y1
    )
    assert abs(crossing) <= 0.15, f"the path crosses the door at x = {crossing:.2f}, off its middle"
    # Priced, not forbidden: with the door shut the goal is reached across where the screen may be.
    shut = classes.copy()
    for x in np.arange(-0.5, 0.55, 0.05):
        shut[grid.world_to_cell(float(x), 0.0)] = CellClass.OBSTACLE
    across = plan(shut, start, goal, grid=grid, config=COST, surfaces=told)
    assert across.length_m < 8.0
