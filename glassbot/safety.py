"""Safety checks that hold the robot still: stale data, bumpers and stalls, obstacles too close.

Pure functions of the latest data, each giving a `Hold` reason (or None / True). On every scan the
daemon asks `stale` and `base_fault` before it commands the base, and `beam_ahead` and
`mapped_obstacle_ahead` before it drives forward; it commands zero (or only the turn, for an
obstacle ahead) while one gives a reason, and a base fault also fails the mission. A turn on the
spot goes only where its corners' sweep has room (glassbot/turning.py). The robot's own 2 s
watchdog is the backstop behind this, never the plan.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from glassbot.config import Mount, RobotConfig, SafetyConfig
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapper.near import SELF_RANGE_M
from glassbot.mission import FailReason
from glassbot.planner.surfaces import PANE_RADIUS_M, CellSurfaces
from glassbot.types import LaserScan, Odometry, Pose2D


class Hold(enum.StrEnum):
    """Why the robot is held still."""

    NO_SCAN = "no_scan"
    STALE_SCAN = "stale_scan"
    NO_ODOMETRY = "no_odometry"
    STALE_ODOMETRY = "stale_odometry"
    BUMPER = "bumper"
    STALL = "stall"
    OBSTACLE_AHEAD = "obstacle_ahead"
    MAPPED_OBSTACLE_AHEAD = "mapped_obstacle_ahead"
    NO_PLAN = "no_plan"  # the planner found no way yet; the mission waits (glassbot/replanning.py)
    LOCALIZING = "localizing"  # after an outage, until a scan matches the map again
    NO_ROOM_TO_TURN = "no_room_to_turn"  # a turn in place would sweep a corner into something


@dataclass(frozen=True, slots=True)
class Freshness:
    scan_stamp: float | None
    scan_period: float
    odometry_stamp: float | None
    odometry_period: float


def stale(cfg: SafetyConfig, now: float, f: Freshness) -> Hold | None:
    """Scans older than `stale_scan_periods` periods or SIPs older than `stale_odometry_cycles` cycles."""
    if f.scan_stamp is None:
        return Hold.NO_SCAN
    if now - f.scan_stamp > cfg.stale_scan_periods * f.scan_period:
        return Hold.STALE_SCAN
    if f.odometry_stamp is None:
        return Hold.NO_ODOMETRY
    if now - f.odometry_stamp > cfg.stale_odometry_cycles * f.odometry_period:
        return Hold.STALE_ODOMETRY
    return None


# A base fault does not only hold the robot: it ends the mission, with this reason.
FAULT_REASONS: dict[Hold, FailReason] = {Hold.BUMPER: FailReason.BUMPER, Hold.STALL: FailReason.STALL}


def base_fault(odo: Odometry) -> Hold | None:
    """A pressed bumper or a stalled wheel in the latest SIP (a key of `FAULT_REASONS`)."""
    if odo.bumped:
        return Hold.BUMPER
    if odo.stalled:
        return Hold.STALL
    return None


def _stopping_box(cfg: SafetyConfig, robot: RobotConfig, v: float, reach: float) -> tuple[float, float]:
    """The box ahead of the robot (robot frame) that must be clear to drive forward at speed v:
    (depth from the centre of rotation, half width).

    `reach` is how far the robot's centre goes on this heading before it turns: the distance to the
    waypoint it drives to. The box ends that far ahead (plus the braking distance) when that is
    nearer than the stopping distance: a wall beyond a corner of the path is not in the robot's way,
    and a box through it would hold the robot short of the corner for ever (the planner lets the path
    come to 0.30 m of an obstacle's cell, 0.225 m of its edge, in a doorway; the box reaches 0.56 m).
    """
    # As wide as the robot (`robot:`): the planner keeps its path clear of obstacles by the inscribed
    # radius and more, so an obstacle beside the path is never inside this box, one ahead always is.
    depth = robot.front_m + min(cfg.stopping_distance_m, max(0.0, reach)) + 0.5 * v * v
    return depth, robot.width_m / 2.0


def beam_ahead(
    cfg: SafetyConfig,
    scan: LaserScan,
    mount: Mount,
    v: float,
    *,
    robot: RobotConfig,
    reach: float = math.inf,
) -> bool:
    """A raw echo inside the stopping box ahead (checked only when driving forward)."""
    if v <= 0.0:
        return False
    r = scan.ranges.astype(np.float64)
    a = scan.angles() + mount.theta
    valid = r > SELF_RANGE_M
    x = mount.x + r * np.cos(a)
    y = mount.y + r * np.sin(a)
    depth, half = _stopping_box(cfg, robot, v, reach)
    # Never shorter than the circle a turn on the spot sweeps, and a little: what the laser sees
    # ahead then holds the robot out of its corners' reach when it turns to go round (a P3-DX's rear
    # corners are 0.31 m from its centre of rotation; held 0.30 m from a pane's echoes, it swung one
    # into the glass: glass_room). Echoes only: a mapped cell held the robot short of a waypoint
    # the path turns at, beside the cell, until the box refused a glass room's only door.
    depth = max(depth, robot.circumscribed_radius_m + TURN_CLEARANCE_M)
    inside = valid & (x > 0.0) & (x < depth) & (np.abs(y) < half)
    return bool(inside.any())


# How much farther than its corners reach an echo ahead holds the robot (the range noise, 12 mm).
TURN_CLEARANCE_M = 0.05


def mapped_obstacle_ahead(
    cfg: SafetyConfig,
    classes: npt.NDArray[np.int8],
    grid: GridSpec,
    pose: Pose2D,
    v: float,
    *,
    robot: RobotConfig,
    reach: float = math.inf,
    surfaces: Callable[[npt.NDArray[np.int64]], CellSurfaces | None] | None = None,
) -> bool:
    """An OBSTACLE cell of the map inside the stopping box (glass the laser no longer sees). With
    `surfaces` (where in given flat cells their obstacles lie: glassbot/planner/surfaces.py), a cell
    whose obstacle is known to lie outside the box does not count: the planner passes a doorway as
    near its jambs."""
    if v <= 0.0:
        return False
    rows, cols = box_cells(cfg, grid, pose, v, robot=robot, reach=reach)
    hit = classes[rows, cols] == CellClass.OBSTACLE
    if not hit.any():
        return False
    if surfaces is None:
        return True
    cells = np.unique(rows[hit].astype(np.int64) * grid.width + cols[hit])
    depth, half = _stopping_box(cfg, robot, v, reach)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    where = surfaces(cells)
    if where is None:
        return True

    def local(x: float, y: float) -> tuple[float, float]:
        dx, dy = x - pose.x, y - pose.y
        return c * dx + s * dy, -s * dx + c * dy

    for k in cells:
        if np.isfinite(where.x0[k]):  # a pane's piece
            a, b = local(where.x0[k], where.y0[k]), local(where.x1[k], where.y1[k])
            if _segment_meets_box(a, b, depth, half, PANE_RADIUS_M + where.margin):
                return True
        elif where.mask[k]:  # the sub-squares its echoes fell in
            for x0, y0, x1, y1 in where.sub_squares(grid, int(k)):
                centre = local(0.5 * (x0 + x1), 0.5 * (y0 + y1))
                slack = 0.5 * math.hypot(x1 - x0, y1 - y0) + where.margin
                if _segment_meets_box(centre, centre, depth, half, slack):
                    return True
        else:
            return True  # anywhere in its square
    return False


def box_cells(
    cfg: SafetyConfig,
    grid: GridSpec,
    pose: Pose2D,
    v: float,
    *,
    robot: RobotConfig,
    reach: float = math.inf,
    beyond_m: float = 0.0,
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """The cells (rows, cols, with repeats) that the stopping box at speed `v` lies over, from
    `beyond_m` ahead of the robot's centre on."""
    depth, half = _stopping_box(cfg, robot, v, reach)
    step = grid.resolution / 2.0
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    xs = np.arange(min(beyond_m, depth), depth + 1e-9, step)
    fx, fy = np.meshgrid(xs, np.arange(-half, half + 1e-9, step))
    rows, cols = grid.world_to_cells((pose.x + c * fx - s * fy).ravel(), (pose.y + s * fx + c * fy).ravel())
    ok = (rows >= 0) & (rows < grid.height) & (cols >= 0) & (cols < grid.width)
    return rows[ok], cols[ok]


def _segment_meets_box(
    a: tuple[float, float], b: tuple[float, float], depth: float, half: float, radius: float
) -> bool:
    """Whether the segment a-b comes within `radius` of the box [0, depth] × [-half, half]."""
    n = max(2, math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / 0.005) + 1)
    for t in np.linspace(0.0, 1.0, n):
        x = a[0] + t * (b[0] - a[0])
        y = a[1] + t * (b[1] - a[1])
        dx = max(0.0 - x, 0.0, x - depth)
        dy = max(-half - y, 0.0, y - half)
        if math.hypot(dx, dy) <= radius:
            return True
    return False
