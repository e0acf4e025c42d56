from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from glassbot import safety
from glassbot.config import Mount, RobotConfig, SafetyConfig
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mission import FailReason
from glassbot.planner import surfaces
from glassbot.planner.surfaces import CellSurfaces
from glassbot.types import LaserScan, Odometry, Pose2D

CFG = SafetyConfig()
P3DX = RobotConfig()


def _scan(ranges: np.ndarray) -> LaserScan:
    return LaserScan(
        ranges=ranges.astype(np.float32),
        angle_min=-3 * math.pi / 4,
        angle_increment=math.radians(0.25),
        stamp=0.0,
    )


def test_stale_scans_and_odometry_hold_the_robot() -> None:
    fresh = safety.Freshness(scan_stamp=10.0, scan_period=0.04, odometry_stamp=10.0, odometry_period=0.1)
    assert safety.stale(CFG, 10.1, fresh) is None
    assert safety.stale(CFG, 10.13, fresh) is safety.Hold.STALE_SCAN
    late_odo = safety.Freshness(scan_stamp=10.3, scan_period=0.04, odometry_stamp=10.0, odometry_period=0.1)
    assert safety.stale(CFG, 10.31, late_odo) is safety.Hold.STALE_ODOMETRY
    assert safety.stale(CFG, 0.0, safety.Freshness(None, 0.04, None, 0.1)) is safety.Hold.NO_SCAN


def test_bumper_and_stall() -> None:
    base = Odometry(pose=Pose2D(), v=0.0, omega=0.0, stamp=0.0)
    assert safety.base_fault(base) is None
    assert safety.base_fault(Odometry(Pose2D(), 0, 0, 0, bumpers=(False, True))) is safety.Hold.BUMPER
    assert safety.base_fault(Odometry(Pose2D(), 0, 0, 0, stalled=True)) is safety.Hold.STALL


def test_every_base_fault_fails_the_mission_with_its_own_reason() -> None:
    faults = {
        safety.base_fault(Odometry(Pose2D(), 0, 0, 0, stalled=stalled, bumpers=bumpers))
        for stalled in (False, True)
        for bumpers in ((), (False,), (True,), (False, True, False))
    } - {None}
    assert faults == set(safety.FAULT_REASONS)
    assert safety.FAULT_REASONS == {
        safety.Hold.BUMPER: FailReason.BUMPER,
        safety.Hold.STALL: FailReason.STALL,
    }


def test_beam_ahead_only_inside_the_box_and_only_when_driving() -> None:
    mount = Mount(x=0.0)
    clear = np.full(1081, 5.0)
    assert not safety.beam_ahead(CFG, _scan(clear), mount, 0.3, robot=P3DX)
    close = clear.copy()
    close[540] = 0.4  # straight ahead, inside 0.21 + 0.35
    assert safety.beam_ahead(CFG, _scan(close), mount, 0.3, robot=P3DX)
    assert not safety.beam_ahead(CFG, _scan(close), mount, 0.0, robot=P3DX)  # turning in place is allowed
    beside = clear.copy()
    beside[540 + 360] = 0.4  # 90° left: not ahead
    assert not safety.beam_ahead(CFG, _scan(beside), mount, 0.3, robot=P3DX)
    no_echo = clear.copy()
    no_echo[540] = 0.0
    assert not safety.beam_ahead(CFG, _scan(no_echo), mount, 0.3, robot=P3DX)


def test_mapped_obstacle_ahead() -> None:
    grid = GridSpec(0.15, 40, 40, -3.0, -3.0)
    classes = np.full(grid.shape, CellClass.FREE, dtype=np.int8)
    assert not safety.mapped_obstacle_ahead(CFG, classes, grid, Pose2D(0, 0, 0), 0.3, robot=P3DX)
    r, c = grid.world_to_cell(0.45, 0.0)
    classes[r, c] = CellClass.OBSTACLE
    assert safety.mapped_obstacle_ahead(CFG, classes, grid, Pose2D(0, 0, 0), 0.3, robot=P3DX)
    assert not safety.mapped_obstacle_ahead(CFG, classes, grid, Pose2D(0, 0, math.pi), 0.3, robot=P3DX)


def test_the_box_ends_where_the_robot_turns() -> None:
    # A wall 0.45 m ahead, inside the stopping distance: it holds the robot driving on, but not one
    # whose waypoint (where it turns) is 0.1 m ahead, with the wall 0.35 m beyond it.
    mount = Mount(x=0.0)
    wall = np.full(1081, 5.0)
    wall[530:551] = 0.45
    assert safety.beam_ahead(CFG, _scan(wall), mount, 0.1, robot=P3DX)
    assert safety.beam_ahead(CFG, _scan(wall), mount, 0.1, robot=P3DX, reach=1.0)
    assert not safety.beam_ahead(CFG, _scan(wall), mount, 0.1, robot=P3DX, reach=0.1)
    grid = GridSpec(0.15, 40, 40, -3.0, -3.0)
    classes = np.full(grid.shape, CellClass.FREE, dtype=np.int8)
    r, c = grid.world_to_cell(0.5, 0.0)
    classes[r, c] = CellClass.OBSTACLE  # the cell spans 0.45-0.60 m
    assert safety.mapped_obstacle_ahead(CFG, classes, grid, Pose2D(0, 0, 0), 0.1, robot=P3DX, reach=1.0)
    assert not safety.mapped_obstacle_ahead(CFG, classes, grid, Pose2D(0, 0, 0), 0.1, robot=P3DX, reach=0.1)


def test_the_box_reaches_past_the_circle_a_turn_on_the_spot_sweeps() -> None:
    # A P3-DX's rear corners are 0.31 m from its centre of rotation. Held by a pane 0.30 m ahead, it
    # turned on the spot to go round and swung a corner into the glass (glass_room): whatever holds
    # it must lie beyond that circle, however near the waypoint where it turns.
    assert P3DX.circumscribed_radius_m == pytest.approx(0.31, abs=0.005)
    mount = Mount(x=0.0)
    for ahead in (0.30, 0.33, 0.35):
        pane = np.full(1081, 5.0)
        pane[530:551] = ahead
        for reach in (0.0, 0.05, 0.1):
            assert safety.beam_ahead(CFG, _scan(pane), mount, 0.05, robot=P3DX, reach=reach), (ahead, reach)
    pane[530:551] = 0.38  # beyond it, and beyond the waypoint: the robot drives on and turns there
    assert not safety.beam_ahead(CFG, _scan(pane), mount, 0.05, robot=P3DX, reach=0.1)


def test_the_box_is_as_wide_and_as_far_ahead_as_the_robots_footprint() -> None:
    # An echo 0.20 m to the left, 0.3 m ahead: beside the 0.381 m wide P3-DX, in front of a 0.5 m wide robot.
    mount = Mount(x=0.0)
    ranges = np.full(1081, 5.0)
    beam = 540 + round(math.degrees(math.atan2(0.20, 0.30)) / 0.25)
    ranges[beam] = math.hypot(0.20, 0.30)
    wide = RobotConfig(width_m=0.5)
    assert not safety.beam_ahead(CFG, _scan(ranges), mount, 0.1, robot=P3DX)
    assert safety.beam_ahead(CFG, _scan(ranges), mount, 0.1, robot=wide)
    # The box starts at the front bumper: 0.3 m more of nose moves a 0.7 m deep obstacle into it.
    ahead = np.full(1081, 5.0)
    ahead[540] = 0.7
    assert not safety.beam_ahead(CFG, _scan(ahead), mount, 0.1, robot=P3DX)
    assert safety.beam_ahead(CFG, _scan(ahead), mount, 0.1, robot=RobotConfig(front_m=0.4))
    grid = GridSpec(0.15, 40, 40, -3.0, -3.0)
    classes = np.full(grid.shape, CellClass.FREE, dtype=np.int8)
    r, c = grid.world_to_cell(0.3, 0.25)  # the cell spans y 0.15-0.30 (its edge 0.15 m to the left)
    classes[r, c] = CellClass.OBSTACLE
    assert safety.mapped_obstacle_ahead(CFG, classes, grid, Pose2D(0, 0, 0), 0.1, robot=P3DX)
    classes[r, c] = CellClass.FREE
    r, c = grid.world_to_cell(0.3, 0.30)  # spans y 0.30-0.45: beside the P3-DX, not a 0.7 m wide robot
    classes[r, c] = CellClass.OBSTACLE
    assert not safety.mapped_obstacle_ahead(CFG, classes, grid, Pose2D(0, 0, 0), 0.1, robot=P3DX)
    wide = RobotConfig(width_m=0.7)
    assert safety.mapped_obstacle_ahead(CFG, classes, grid, Pose2D(0, 0, 0), 0.1, robot=wide)


def test_a_cell_whose_echoes_lie_beside_the_box_does_not_hold_the_robot() -> None:
    # A jamb's cell spans y 0.15-0.30, inside the box's sampled width (half of 0.381 m), but its echoes
    # fell in its outer sub-squares (y ≥ 0.2625): beside the robot passing a doorway, not ahead of it.
    grid = GridSpec(0.15, 40, 40, -3.0, -3.0)
    classes = np.full(grid.shape, CellClass.FREE, dtype=np.int8)
    r, c = grid.world_to_cell(0.3, 0.25)
    classes[r, c] = CellClass.OBSTACLE
    cell = r * grid.width + c
    masks = np.zeros(grid.width * grid.height, np.uint16)
    pose, v = Pose2D(0, 0, 0), 0.1

    def where(bits: int) -> Callable[[np.ndarray], CellSurfaces]:
        masks[cell] = bits
        return lambda cells: surfaces.build(grid, masks, np.zeros(0, np.int64), panes=[], margin_m=0.02)

    assert safety.mapped_obstacle_ahead(CFG, classes, grid, pose, v, robot=P3DX)
    top_row = 0b1111 << (3 * surfaces.SUB)
    assert not safety.mapped_obstacle_ahead(CFG, classes, grid, pose, v, robot=P3DX, surfaces=where(top_row))
    assert safety.mapped_obstacle_ahead(CFG, classes, grid, pose, v, robot=P3DX, surfaces=where(0b1111))
    # Unknown where in the cell: the whole square counts, as without surfaces.
    assert safety.mapped_obstacle_ahead(CFG, classes, grid, pose, v, robot=P3DX, surfaces=where(0))
