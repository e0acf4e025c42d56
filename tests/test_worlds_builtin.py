"""The built-in worlds: the paper's env1–env3 as section 6.1 describes them, our own worlds, the
paper's assumption 2, a way around the glass wide enough for the inflated robot, and the missions:
start and destination with the glass between them, a way the planner finds in the ground truth."""

from __future__ import annotations

import itertools
import math
from collections import deque
from typing import Any

import msgspec
import numpy as np
import numpy.typing as npt
import pytest

from glassbot.config import PlannerConfig, RobotConfig
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.planner import Plan, Unreachable, lethal_radius_m, plan
from glassbot.sim.drives import AlongDrive, ApproachDrive
from glassbot.sim.world import Segments, SegmentSpec, World, builtin_names
from glassbot.types import Pose2D

PAPER = ("env1", "env2", "env3")
GLASS_WORLDS = ("glass_room", "glass_corridor", "glass_corner", "glass_hall")
# Worlds whose mission starts on one side of the glass and ends on the other (the corridor's runs
# along the glass, from one end to the other).
ACROSS_GLASS = (*PAPER, "glass_room", "glass_corner", "glass_hall")
PLANNER = PlannerConfig()
ROBOT = RobotConfig()
GRIDS = [(0.15, 0.0), (0.15, 0.075), (0.05, 0.0)]  # resolution, shift of the origin (metres)


def test_the_papers_rooms_and_our_glass_worlds_ship() -> None:
    names = builtin_names()
    assert set(PAPER) <= set(names)
    assert set(GLASS_WORLDS) <= set(names)


@pytest.mark.parametrize("name", PAPER)
def test_the_papers_rooms_are_4_by_3_53_m_with_three_5_mm_panes_and_5_by_4_cm_posts(name: str) -> None:
    w = World.builtin(name)
    assert w.bounds() == pytest.approx((0.0, 0.0, 4.0, 3.53))
    s = w.segments
    assert int(s.glass.sum()) == 3
    assert s.thickness[s.glass] == pytest.approx(0.005)
    # Two posts, 5 cm × 4 cm, each in a gap between two panes.
    posts = [p for p in w.solids if len(p) == 4 and _rect_size(p) == pytest.approx((0.05, 0.04))]
    assert len(posts) == 2
    for p in posts:
        centre = p.mean(axis=0)
        pane_ends = np.concatenate([np.column_stack([s.ax, s.ay]), np.column_stack([s.bx, s.by])])[
            np.concatenate([s.glass, s.glass])
        ]
        near = np.hypot(*(pane_ends - centre).T) < 0.04
        assert near.sum() == 2  # two pane ends meet at the post


def test_env1_is_in_line_env2_has_a_right_angle_env3_adds_a_diamond() -> None:
    def pane_directions(w: World) -> set[int]:
        s = w.segments
        return {
            round(math.degrees(math.atan2(abs(s.by[i] - s.ay[i]), abs(s.bx[i] - s.ax[i]))))
            for i in np.where(s.glass)[0]
        }

    assert pane_directions(World.builtin("env1")) == {0}
    assert pane_directions(World.builtin("env2")) == {0, 90}
    env3 = World.builtin("env3")
    assert pane_directions(env3) == {0}
    diamonds = [p for p in env3.solids if len(p) == 4 and _rect_size(p) != pytest.approx((0.05, 0.04))]
    assert len(diamonds) == 1
    d = diamonds[0]
    # A diamond: its edges are at 45° to the room's walls.
    edges = np.diff(np.vstack([d, d[:1]]), axis=0)
    assert np.abs(np.abs(edges[:, 0]) - np.abs(edges[:, 1])).max() < 1e-9
    # env3 is env1 plus the diamond.
    env1 = World.builtin("env1")
    assert len(env3.segments) == len(env1.segments) + 4


@pytest.mark.parametrize("name", PAPER)
def test_assumption_2_nothing_opaque_right_behind_the_glass(name: str) -> None:
    """Along every pane (away from its frame posts), on both sides, the nearest opaque surface is
    at least half a metre away (the paper's D_min; at 15 cm cells, three cells and more)."""
    w = World.builtin(name)
    s = w.segments
    opaque = ~s.glass
    for i in np.where(s.glass)[0]:
        a, b = np.array([s.ax[i], s.ay[i]]), np.array([s.bx[i], s.by[i]])
        length = float(np.hypot(*(b - a)))
        u = (b - a) / length
        normal = np.array([-u[1], u[0]])
        for t in np.linspace(0.1, length - 0.1, 12):
            p = a + t * u
            for side in (normal, -normal):
                d = _ray_to_segments(p, side, s, opaque)
                assert d >= 0.5, f"{name}: opaque surface {d:.2f} m behind {s.names[i]} at {p}"


@pytest.mark.parametrize("name", (*PAPER, *GLASS_WORLDS))
def test_the_mission_target_is_the_first_goal_named_destination(name: str) -> None:
    assert next(iter(World.builtin(name).goals)) == "destination"


@pytest.mark.parametrize("name", ACROSS_GLASS)
def test_the_glass_stands_between_the_start_and_the_destination(name: str) -> None:
    w = World.builtin(name)
    assert _panes_crossed(w, w.goals["destination"].x, w.goals["destination"].y)


def test_the_glass_corridor_runs_end_to_end_between_two_glass_fronts() -> None:
    w = World.builtin("glass_corridor")
    start, goal = w.start, w.goals["destination"]
    assert start.distance_to(goal) >= 8.0
    assert not _panes_crossed(w, goal.x, goal.y)  # straight down the corridor
    # Glass on both sides all the way: across the corridor (1.8-2.0 m wide, the mission on its
    # centre line) the first surface is 0.9-1.0 m away, and it is a pane (or, now and then, a post).
    s = w.segments
    firsts_glass = []
    for t in np.linspace(0.0, 1.0, 20):
        p = np.array([start.x + t * (goal.x - start.x), start.y + t * (goal.y - start.y)])
        for side in (np.array([0.0, 1.0]), np.array([0.0, -1.0])):
            pane = _ray_to_segments(p, side, s, s.glass)
            wall = _ray_to_segments(p, side, s, ~s.glass)
            assert 0.9 <= min(pane, wall) <= 1.0, f"{p} is not 0.9-1.0 m from the front"
            firsts_glass.append(pane < wall)
    assert np.mean(firsts_glass) >= 0.9


def test_the_glass_rooms_only_way_in_is_its_0_80_m_door_and_the_default_planner_takes_it() -> None:
    """The default planner (cost mode, around the robot's footprint) finds the way into the room at
    every grid tried, and it goes through the door (0.21 m a side for the 0.381 m P3-DX). The paper
    mode's disk (circumscribed radius + margin) does not fit. With the door shut, there is no way in."""
    w = World.builtin("glass_room")
    for resolution, shift in GRIDS:
        grid = _grid(w, resolution, shift)
        p = _plan_to(w, grid, "destination", PLANNER)
        xs, ys = _path_xy(grid, p.path)
        through_door = (np.abs(xs - 4.5) < resolution) & (ys > 3.40) & (ys < 4.20)
        assert through_door.any(), f"the path at {resolution} m cells does not go through the door"
        _assert_driven_clear(w, (w.start.x, w.start.y), p.waypoints)
    with pytest.raises(Unreachable):
        _plan_to(w, _grid(w, 0.15, 0.0), "destination", PlannerConfig(mode="paper"))
    leaf = SegmentSpec(start=(4.5, 3.40), end=(4.5, 4.20), name="leaf")
    shut = World(msgspec.structs.replace(w.spec, segments=[*w.spec.segments, leaf]))
    with pytest.raises(Unreachable):
        _plan_to(shut, _grid(shut, 0.05, 0.0), "destination", PLANNER)


@pytest.mark.parametrize("name", builtin_names())
@pytest.mark.parametrize(("resolution", "shift"), GRIDS)
def test_every_goal_is_reachable_by_the_inflated_robot(name: str, resolution: float, shift: float) -> None:
    w = World.builtin(name)
    grid = _grid(w, resolution, shift)
    # The cells the planner's robot may not stand in: 0.30 m at 15 cm cells, 0.23 m at 5 cm.
    blocked = _inflate(w.rasterize(grid).occupied, lethal_radius_m(PLANNER, ROBOT, resolution) / resolution)
    start = grid.world_to_cell(w.start.x, w.start.y)
    assert not blocked[start], f"{name}: the start is inside an inflated obstacle"
    reach = _bfs(blocked, start)
    for goal_name, g in w.goals.items():
        cell = grid.world_to_cell(g.x, g.y)
        assert reach[cell], f"{name}: {goal_name} cannot be reached at {resolution} m cells"


@pytest.mark.parametrize("name", builtin_names())
@pytest.mark.parametrize(("resolution", "shift"), GRIDS)
def test_the_planner_finds_a_way_to_every_goal_in_the_ground_truth(
    name: str, resolution: float, shift: float
) -> None:
    """The daemon's planner, with its defaults, over the true map (every surface an obstacle, glass
    included): a plan to each goal, and the robot driving its waypoints touches nothing."""
    w = World.builtin(name)
    grid = _grid(w, resolution, shift)
    for goal_name in w.goals:
        p = _plan_to(w, grid, goal_name, PLANNER)
        _assert_driven_clear(w, (w.start.x, w.start.y), p.waypoints)


@pytest.mark.parametrize("name", builtin_names())
def test_no_drive_touches_anything(name: str) -> None:
    w = World.builtin(name)
    assert w.drives
    for drive in w.drives:
        tr = w.trajectory(drive)
        hits = [p for p in tr.poses() if w.footprint_collides(p, ROBOT)]
        assert not hits, f"{name}.{drive} collides at {hits[0]}"


@pytest.mark.parametrize("name", builtin_names())
def test_the_papers_two_driving_methods_are_there(name: str) -> None:
    w = World.builtin(name)
    m1, m2 = w.drives["method1"], w.drives["method2"]
    assert isinstance(m1, AlongDrive) and m1.distance == pytest.approx(0.30)
    assert isinstance(m2, ApproachDrive) and m2.distance == pytest.approx(0.30)
    assert m2.angle_deg == pytest.approx(45.0)
    # Both drive along the glass: the wall line they follow lies on a pane's line and overlaps it.
    s = w.segments
    for m in (m1, m2):
        (ax, ay), (bx, by) = m.wall
        along = [
            i
            for i in np.where(s.glass)[0]
            if _on_line((ax, ay), (s.ax[i], s.ay[i]), (s.bx[i], s.by[i]))
            and _on_line((bx, by), (s.ax[i], s.ay[i]), (s.bx[i], s.by[i]))
            and _overlap((ax, ay), (bx, by), (s.ax[i], s.ay[i]), (s.bx[i], s.by[i])) > 0.5
        ]
        assert along, f"{name}: {m.wall} runs along no pane"


# -- helpers ---------------------------------------------------------------------------------------


def _grid(w: World, resolution: float, shift: float) -> GridSpec:
    """A grid over the world with half a metre to spare, its origin moved by `shift`."""
    x0, y0, x1, y1 = w.bounds()
    ox, oy = x0 - 0.5 - shift, y0 - 0.5 - shift
    return GridSpec(
        resolution, math.ceil((x1 - ox + 0.5) / resolution), math.ceil((y1 - oy + 0.5) / resolution), ox, oy
    )


def _plan_to(w: World, grid: GridSpec, goal: str, config: PlannerConfig) -> Plan:
    """The planner's plan from the start to a goal over the ground truth: every surface an obstacle."""
    occupied = w.rasterize(grid).occupied
    classes = np.where(occupied, np.int8(CellClass.OBSTACLE), np.int8(CellClass.FREE)).astype(np.int8)
    g = w.goals[goal]
    return plan(classes, (w.start.x, w.start.y), (g.x, g.y), grid=grid, config=config)


def _path_xy(
    grid: GridSpec, cells: npt.NDArray[np.int32]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    return grid.cell_centres(cells[:, 0], cells[:, 1])


def _assert_driven_clear(
    w: World, start: tuple[float, float], waypoints: tuple[tuple[float, float], ...]
) -> None:
    """The robot, driven straight from waypoint to waypoint facing its way, touches nothing (its
    footprint, glass included)."""
    for (x0, y0), (x1, y1) in itertools.pairwise([start, *waypoints]):
        heading = math.atan2(y1 - y0, x1 - x0)
        n = max(2, math.ceil(math.hypot(x1 - x0, y1 - y0) / 0.02) + 1)
        for x, y in zip(np.linspace(x0, x1, n), np.linspace(y0, y1, n), strict=True):
            touched = w.footprint_collides(Pose2D(float(x), float(y), heading), ROBOT)
            assert not touched, (
                f"{w.name}: the leg to ({x1:.2f}, {y1:.2f}) touches a surface at ({x:.2f}, {y:.2f})"
            )


def _panes_crossed(w: World, x: float, y: float) -> list[int]:
    """The panes that the straight line from the start to (x, y) passes through."""
    s = w.segments
    return [i for i in np.where(s.glass)[0] if _segments_cross((w.start.x, w.start.y), (x, y), s, i)]


def _on_line(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether p lies on the infinite line through a and b (within a millimetre)."""
    ux, uy = b[0] - a[0], b[1] - a[1]
    return abs(ux * (p[1] - a[1]) - uy * (p[0] - a[0])) / math.hypot(ux, uy) < 1e-3


def _overlap(
    p: tuple[float, float], q: tuple[float, float], a: tuple[float, float], b: tuple[float, float]
) -> float:
    """How much of segment a-b lies between p and q, both on its line (metres)."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    tp = (p[0] - a[0]) * ux + (p[1] - a[1]) * uy
    tq = (q[0] - a[0]) * ux + (q[1] - a[1]) * uy
    return max(0.0, min(max(tp, tq), length) - max(min(tp, tq), 0.0))


def _rect_size(p: npt.NDArray[np.float64]) -> tuple[float, float]:
    sides = np.hypot(*np.diff(np.vstack([p, p[:1]]), axis=0).T)
    return float(sides[0]), float(sides[1])


def _ray_to_segments(
    p: npt.NDArray[np.float64], d: npt.NDArray[np.float64], s: Segments, which: Any
) -> float:
    """Distance along the ray p + t d to the nearest of the segments `s[which]` (inf: none)."""
    ax, ay, bx, by = s.ax[which], s.ay[which], s.bx[which], s.by[which]
    ex, ey = bx - ax, by - ay
    den = d[0] * ey - d[1] * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((ax - p[0]) * ey - (ay - p[1]) * ex) / den
        u = ((ax - p[0]) * d[1] - (ay - p[1]) * d[0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 1e-9) & (u >= 0) & (u <= 1)
    return float(t[ok].min()) if ok.any() else math.inf


def _segments_cross(p: tuple[float, float], q: tuple[float, float], s: Segments, i: int) -> bool:
    d = np.array([q[0] - p[0], q[1] - p[1]])
    length = float(np.hypot(*d))
    t = _ray_to_segments(np.array(p), d / length, s, slice(i, i + 1))
    return t < length


def _inflate(occupied: npt.NDArray[np.bool_], radius_cells: float) -> npt.NDArray[np.bool_]:
    """Cells whose centre lies within `radius_cells` of an occupied cell's centre."""
    out = occupied.copy()
    r = math.floor(radius_cells)
    h, w = occupied.shape
    for dr in range(-r, r + 1):
        for dc in range(-r, r + 1):
            if dr * dr + dc * dc > radius_cells * radius_cells:
                continue
            shifted = np.zeros_like(occupied)
            shifted[max(dr, 0) : h + min(dr, 0), max(dc, 0) : w + min(dc, 0)] = occupied[
                max(-dr, 0) : h + min(-dr, 0), max(-dc, 0) : w + min(-dc, 0)
            ]
            out |= shifted
    return out


def _bfs(blocked: npt.NDArray[np.bool_], start: tuple[int, int]) -> npt.NDArray[np.bool_]:
    """4-connected reachability from `start` over free cells."""
    seen = np.zeros_like(blocked)
    seen[start] = True
    queue = deque([start])
    h, w = blocked.shape
    while queue:
        r, c = queue.popleft()
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= nr < h and 0 <= nc < w and not blocked[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                queue.append((nr, nc))
    return seen
