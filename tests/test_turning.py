"""Turning on the spot with the P3-DX's rectangular footprint: what `turning.choose` lets the robot
do is checked against the simulator's own collision test (`World.footprint_collides`), on posts
placed round the robot as a door's jambs stand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glassbot import turning
from glassbot.config import Mount, RobotConfig
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.sim.world import World
from glassbot.turning import Move, Nearby
from glassbot.types import LaserScan, Pose2D

P3DX = RobotConfig()
JAMB = 0.05  # a door's aluminium jamb, 50 mm square
ORIGIN = Pose2D()


def posts_world(centres: list[tuple[float, float]]) -> World:
    """A world of `JAMB` posts, square to its axes."""
    return World.from_mapping(
        {
            "version": 1,
            "walls": [{"points": [[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]], "closed": True}],
            "posts": [{"center": list(c), "size": [JAMB, JAMB]} for c in centres],
            "start": {"x": -4.0, "y": -4.0, "theta_deg": 0.0},  # out of the way
        }
    )


def outlines(centres: list[tuple[float, float]], pose: Pose2D = ORIGIN) -> Nearby:
    """The posts' outlines as the laser's echoes a centimetre apart, seen from `pose`."""
    points: list[tuple[float, float]] = []
    h = JAMB / 2.0
    for cx, cy in centres:
        for t in np.linspace(-h, h, 6):
            points += [(cx + t, cy - h), (cx + t, cy + h), (cx - h, cy + t), (cx + h, cy + t)]
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    x = np.array([c * (px - pose.x) + s * (py - pose.y) for px, py in points])
    y = np.array([-s * (px - pose.x) + c * (py - pose.y) for px, py in points])
    return Nearby.of_points(x, y, 0.0)


def towards(error: float) -> tuple[float, float]:
    """A waypoint 2 m away, `error` (rad) to the left of the robot's heading, in its frame."""
    return 2.0 * math.cos(error), 2.0 * math.sin(error)


def collides_on_the_way(world: World, choice: turning.Choice, error: float, pose: Pose2D = ORIGIN) -> bool:
    """Whether what `choice` does first at `pose` (a turn all the way, or a 1 cm creep) touches a
    post."""
    if choice.move is Move.TURN:
        angle = error if choice.sign * error > 0 else error - math.copysign(2 * math.pi, error)
        turned = [Pose2D(pose.x, pose.y, pose.theta + a) for a in np.linspace(0.0, angle, 721)]
        return any(world.footprint_collides(p, P3DX) for p in turned)
    if choice.move is Move.CREEP:
        crept = [pose.compose(Pose2D(choice.sign * d, 0.0, 0.0)) for d in (0.005, 0.01)]
        return any(world.footprint_collides(p, P3DX) for p in crept)
    return False


# The door of glass_room, seen from the robot that hit it: the robot 0.14 m before the door's line
# and 0.115 m north of its middle, facing 33° south of east (the door's line is world x = 4.5).
DOOR_POSE = Pose2D(4.354, 3.915, math.radians(-33.1))
DOOR_JAMBS = [(4.5, 3.375), (4.5, 4.225)]


def test_beside_a_jamb_the_turn_that_would_swing_a_corner_into_it_is_not_taken() -> None:
    # This robot, turned 42° to the right on the spot, swung its rear-left corner into the north
    # jamb (a mission in glass_room). The turn's sweep is refused; it creeps ahead first.
    world = posts_world(DOOR_JAMBS)
    error = math.radians(-90.0)
    short = [Pose2D(DOOR_POSE.x, DOOR_POSE.y, DOOR_POSE.theta + a) for a in np.linspace(0.0, error, 361)]
    assert any(world.footprint_collides(p, P3DX) for p in short)  # the hit
    choice = turning.choose(outlines(DOOR_JAMBS, DOOR_POSE), towards(error), P3DX)
    assert choice.move is Move.CREEP and choice.sign > 0, choice
    assert not collides_on_the_way(world, choice, error, DOOR_POSE)


def test_centred_in_a_door_the_robot_turns_the_short_way() -> None:
    # 0.40 m from each jamb's face, the corners (0.31 m) keep clear: no detour, no creep.
    jambs = [(0.0, 0.425), (0.0, -0.425)]
    for deg in (-170.0, -90.0, -30.0, 30.0, 90.0, 170.0):
        choice = turning.choose(outlines(jambs), towards(math.radians(deg)), P3DX)
        assert choice == turning.Choice(Move.TURN, math.copysign(1.0, deg)), (deg, choice)


def test_boxed_in_by_posts_on_every_side_it_holds() -> None:
    # Posts at 0.27 m all round: every heading sweeps a corner into one, and no creep within
    # CREEP_MAX_M frees it.
    posts = [(0.27 * math.cos(a), 0.27 * math.sin(a)) for a in np.radians([45, 135, 225, 315])]
    posts += [(0.0, 0.24), (0.0, -0.24), (0.32, 0.0), (-0.3, 0.0)]
    assert turning.choose(outlines(posts), towards(math.radians(90.0)), P3DX).move is Move.BLOCKED


@pytest.mark.parametrize("seed", range(40))
def test_no_choice_ever_touches_a_post(seed: int) -> None:
    # Random jambs round the robot, random turns: what it is let do never touches one.
    rng = np.random.default_rng(seed)
    posts: list[tuple[float, float]] = []
    while len(posts) < rng.integers(1, 4):
        a, r = rng.uniform(-math.pi, math.pi), rng.uniform(0.30, 0.55)
        p = (r * math.cos(a), r * math.sin(a))
        if not posts_world([p]).footprint_collides(Pose2D(), P3DX):
            posts.append(p)
    world = posts_world(posts)
    error = float(rng.uniform(-math.pi, math.pi))
    choice = turning.choose(outlines(posts), towards(error), P3DX)
    assert not collides_on_the_way(world, choice, error), (posts, error, choice)


def test_a_wall_it_stands_close_to_does_not_stop_a_turn_away_from_it() -> None:
    # A wall 1 cm beside the robot's left side, as after driving along it: the turn sweeping the
    # corners away from it is free; the one sweeping a corner into it is not.
    ys = np.full(121, P3DX.width_m / 2 + 0.01)
    wall = Nearby.of_points(np.linspace(-0.6, 0.6, 121), ys, 0.0)
    assert turning.choose(wall, towards(math.radians(2.0)), P3DX).move is not Move.TURN  # front-left into it
    backed = turning.choose(wall, towards(math.radians(-2.0)), P3DX)  # front-left away, rear-left into it
    assert backed.move is not Move.TURN or backed.sign > 0


def test_a_mapped_obstacle_the_scan_sees_past_is_left_out_but_a_found_pane_is_kept() -> None:
    grid = GridSpec.around(0.0, 0.0, 4.0, 4.0, 0.15)
    classes = np.full(grid.shape, CellClass.FREE, dtype=np.int8)
    r, c = grid.world_to_cell(0.30, 0.0)  # a cell just ahead of the robot's front
    classes[r, c] = CellClass.OBSTACLE
    angles = np.radians(np.linspace(-135, 135, 1081))
    mount = Mount(0.0, 0.0, 0.0)

    def scan(range_ahead: float) -> LaserScan:
        ranges = np.where(np.abs(angles) < math.radians(10), range_ahead, 3.0).astype(np.float32)
        return LaserScan(ranges, float(angles[0]), float(angles[1] - angles[0]), 0.0)

    def near(s: LaserScan) -> Nearby:
        return turning.near_robot(s, Pose2D(), mount=mount, classes=classes, grid=grid, robot=P3DX)

    seen_past = near(scan(2.0))  # the beams towards the cell echo 2 m away: nothing is there now
    assert not np.any((seen_past.x > 0.2) & (seen_past.x < 0.4) & (np.abs(seen_past.y) < 0.1))
    shadowed = near(scan(0.25))  # the beams end before it: it may be there
    assert np.any((shadowed.x > 0.2) & (shadowed.x < 0.4) & (np.abs(shadowed.y) < 0.1))
