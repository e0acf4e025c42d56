"""Turning on the spot with a rectangular footprint: which way the corners may sweep, or where to
creep first so that they can.

A P3-DX turning in place sweeps the circle of its rear corners (0.31 m), wider than the inscribed
radius the planner keeps from obstacles (0.19 m). Held 0.12 m off the middle of a 0.80 m door, a
turn swung a rear corner into its jamb (glass_room). Before each turn in place the daemon asks
`choose`, with what lies near the robot (`near_robot`): the latest scan's echoes, exact in the
robot's frame; the panes the mapper found, which the laser sees through; and the map's other
obstacles where the scan does not see past them (behind the robot, out of its view or in a shadow),
as the sub-squares their echoes fell in (the whole square where the map keeps none: the paper's
mapper). The planner keeps its path clear of whole squares where an obstacle may go on unseen past
its echoes (glass, close echoes); a turn's corners, 0.31 m from the robot's centre, need the
echoes' own places: a jamb's square, 15 cm on the grid, reached 6 cm into a door. It turns
the short way when that sweep is clear, else the long way; when neither is, it creeps straight
ahead or back to the nearest place (within `CREEP_MAX_M`, however often the creep stops and starts:
follower.py) from which one is; else it holds.

An obstacle counts only where a motion brings the footprint nearer it than `CLEARANCE_M` and nearer
than it is now: what the robot already stands close to (a wall it drove along) never stops a turn
that moves away from it.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from glassbot.config import Mount, RobotConfig
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapper.mirror import SUB
from glassbot.mapper.near import SELF_RANGE_M
from glassbot.planner.surfaces import PANE_RADIUS_M, WHOLE_SQUARE, CellSurfaces, sub_squares_of
from glassbot.types import LaserScan, Pose2D

F64 = npt.NDArray[np.float64]

# How near the footprint may come to an obstacle while turning or creeping: the range noise (12 mm)
# and the tracking's error against the map, a centimetre or so.
CLEARANCE_M = 0.02
# How far the robot may creep, ahead or back, to find room to turn (a door's half clearance is
# 0.40 m, the corners reach 0.31 m: a robot beside its middle is within this of room to turn).
CREEP_MAX_M = 0.15
CREEP_STEP_M = 0.01
CREEP_V_M_S = 0.05  # the least speed a P3-DX drives at (follower.MIN_DRIVE_V)
# How much of a turn under way must stay clear for it to go on: what it takes to stop from the
# follower's top rate (0.8 rad/s at 1.5 rad/s²: 0.21 rad), a scan's worth more, and some.
TURN_AHEAD_RAD = 0.35
# An obstacle this far inside the footprint where the robot stands is not there (the robot would
# stand on it: a stale cell, the tracking's error): it stops no motion.
INSIDE_M = 0.05


class Move(enum.Enum):
    TURN = "turn"
    CREEP = "creep"
    BLOCKED = "blocked"


@dataclass(frozen=True, slots=True)
class Choice:
    """`TURN` by `sign` (+1 left, -1 right) or `CREEP` by `sign` (+1 ahead, -1 back); `BLOCKED`:
    no turn, the robot holds."""

    move: Move
    sign: float = 0.0

    def long_way(self, error: float) -> bool:
        """Whether this is a turn away from a heading error of `error` (rad): the long way round."""
        return self.move is Move.TURN and self.sign * error < 0.0


@dataclass(frozen=True, slots=True)
class Nearby:
    """Obstacles near the robot, in its frame (x ahead, y left, m): points, and how far round each
    point the obstacle may reach."""

    x: F64
    y: F64
    radius: F64

    @classmethod
    def of_points(cls, x: F64, y: F64, radius: float) -> Nearby:
        return cls(np.asarray(x, np.float64), np.asarray(y, np.float64), np.full(len(x), radius))

    def __add__(self, other: Nearby) -> Nearby:
        return Nearby(
            np.concatenate([self.x, other.x]),
            np.concatenate([self.y, other.y]),
            np.concatenate([self.radius, other.radius]),
        )


def near_robot(
    scan: LaserScan,
    pose: Pose2D,
    *,
    mount: Mount,
    classes: npt.NDArray[np.int8],
    grid: GridSpec,
    robot: RobotConfig,
    surfaces: Callable[[npt.NDArray[np.int64]], CellSurfaces | None] | None = None,
) -> Nearby:
    """What a turn in place at `pose` (the robot's pose at `scan`) must keep clear of."""
    panes, cells = mapped(classes, grid, pose, robot, surfaces)
    return echoes(scan, mount, robot) + panes + _not_seen_past(cells, scan, mount)


def reach_m(robot: RobotConfig) -> float:
    """How far from the robot's centre an obstacle can matter to a turn after the longest creep."""
    return robot.circumscribed_radius_m + CREEP_MAX_M + CLEARANCE_M


def echoes(scan: LaserScan, mount: Mount, robot: RobotConfig) -> Nearby:
    """The scan's echoes within `reach_m`, in the robot frame."""
    r = scan.ranges.astype(np.float64)
    a = scan.angles() + mount.theta
    x = mount.x + r * np.cos(a)
    y = mount.y + r * np.sin(a)
    keep = (r > SELF_RANGE_M) & (np.hypot(x, y) < reach_m(robot))
    return Nearby.of_points(x[keep], y[keep], 0.0)


def mapped(
    classes: npt.NDArray[np.int8],
    grid: GridSpec,
    pose: Pose2D,
    robot: RobotConfig,
    surfaces: Callable[[npt.NDArray[np.int64]], CellSurfaces | None] | None = None,
) -> tuple[Nearby, Nearby]:
    """The map's obstacles within `reach_m` of the pose, in the robot frame: the found panes'
    pieces, as points a centimetre apart; the other obstacle cells, as the sub-squares `surfaces`
    gives them (`MapPipeline.surfaces(..., every_echo=True)`), all of them where it gives none."""
    reach = reach_m(robot) + grid.resolution
    r0, c0 = grid.world_to_cell(pose.x - reach, pose.y - reach)
    r1, c1 = grid.world_to_cell(pose.x + reach, pose.y + reach)
    r0, r1 = max(0, min(r0, r1)), min(grid.height - 1, max(r0, r1))
    c0, c1 = max(0, min(c0, c1)), min(grid.width - 1, max(c0, c1))
    rows, cols = np.nonzero(classes[r0 : r1 + 1, c0 : c1 + 1] == CellClass.OBSTACLE)
    cells = (rows + r0).astype(np.int64) * grid.width + (cols + c0)
    where = surfaces(cells) if surfaces is not None and cells.size else None
    sub = grid.resolution / SUB
    pane: tuple[list[float], list[float]] = ([], [])
    square: tuple[list[float], list[float]] = ([], [])
    for k in cells:
        if where is not None and np.isfinite(where.x0[k]):
            ax, ay, bx, by = where.x0[k], where.y0[k], where.x1[k], where.y1[k]
            t = np.linspace(0.0, 1.0, max(2, math.ceil(math.hypot(bx - ax, by - ay) / 0.01) + 1))
            pane[0].extend(ax + t * (bx - ax))
            pane[1].extend(ay + t * (by - ay))
            continue
        mask = int(where.mask[k]) if where is not None else 0
        for x0, y0, x1, y1 in sub_squares_of(grid, int(k), mask or WHOLE_SQUARE):
            square[0].append(0.5 * (x0 + x1))
            square[1].append(0.5 * (y0 + y1))
    c, s = math.cos(pose.theta), math.sin(pose.theta)

    def local(points: tuple[list[float], list[float]], radius: float) -> Nearby:
        dx, dy = np.asarray(points[0]) - pose.x, np.asarray(points[1]) - pose.y
        return Nearby.of_points(c * dx + s * dy, -s * dx + c * dy, radius)

    return local(pane, PANE_RADIUS_M), local(square, 0.5 * sub)


def _not_seen_past(cells: Nearby, scan: LaserScan, mount: Mount) -> Nearby:
    """The points of `cells` (robot frame) but those the scan's beam towards them echoed beyond:
    no opaque obstacle is there now (a found pane, seen through, is kept apart)."""
    lx, ly = cells.x - mount.x, cells.y - mount.y
    rng = np.hypot(lx, ly)
    i = np.rint((np.arctan2(ly, lx) - mount.theta - scan.angle_min) / scan.angle_increment).astype(np.int64)
    seen = (i >= 0) & (i < len(scan.ranges))
    r = np.where(seen, scan.ranges[np.clip(i, 0, len(scan.ranges) - 1)].astype(np.float64), 0.0)
    past = seen & (r > SELF_RANGE_M) & (r > rng + cells.radius + CLEARANCE_M)
    keep = ~past
    return Nearby(cells.x[keep], cells.y[keep], cells.radius[keep])


def choose(
    near: Nearby, target: tuple[float, float], robot: RobotConfig, going: Choice | None = None
) -> Choice:
    """How to turn on the spot to face `target` (robot frame), given what is `near`: the short turn,
    else the long one, else the shortest creep that leads to one, else none.

    What the robot is `going` to do already goes on while the next stretch of it keeps half the
    clearance (a turn: `TURN_AHEAD_RAD` of it; a creep: `CREEP_STEP_M`): it was chosen whole, and
    judged whole again at every scan the echoes' noise at the margin would stop and start it."""
    tx, ty = target
    if ty == 0.0 and tx >= 0.0:
        return Choice(Move.TURN, 0.0)
    relaxed = 0.5 * CLEARANCE_M
    short, long = _turns(tx, ty)
    if going is not None and going.move is Move.TURN:
        left = short if going.sign * short > 0.0 else long  # the rest of the turn it is making
        if _sweep_clear(near, 0.0, math.copysign(min(abs(left), TURN_AHEAD_RAD), left), robot, relaxed):
            return going
    creeping = going is not None and going.move is Move.CREEP
    for angle in (short, long):  # arrived from a creep, the turn needs no more than the creep did
        if _sweep_clear(near, 0.0, angle, robot, relaxed if creeping else CLEARANCE_M):
            return Choice(Move.TURN, math.copysign(1.0, angle))
    if going is not None and creeping and _straight_clear(near, going.sign * CREEP_STEP_M, robot, relaxed):
        return going
    for d in np.arange(CREEP_STEP_M, CREEP_MAX_M + 1e-9, CREEP_STEP_M):
        for sign in (1.0, -1.0):
            x = sign * d
            if _straight_clear(near, x, robot, CLEARANCE_M) and any(
                _sweep_clear(near, x, angle, robot, CLEARANCE_M) for angle in _turns(tx - x, ty)
            ):
                return Choice(Move.CREEP, sign)
    return Choice(Move.BLOCKED)


def _turns(tx: float, ty: float) -> tuple[float, float]:
    """The turns that face (tx, ty) (robot frame): the short way, the long way."""
    error = math.atan2(ty, tx)
    return error, error - math.copysign(2.0 * math.pi, error)


def _gaps(near: Nearby, x: F64, phi: F64, robot: RobotConfig) -> F64:
    """How far each obstacle lies from the footprint with its centre at (x, 0) turned by phi,
    shape (len(x), len(near.x)); below 0: inside."""
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    ox, oy = near.x[None, :] - x[:, None], near.y[None, :]
    lx, ly = c * ox + s * oy, -s * ox + c * oy
    dx = np.maximum(np.maximum(-robot.rear_m - lx, lx - robot.front_m), 0.0)
    dy = np.maximum(np.abs(ly) - 0.5 * robot.width_m, 0.0)
    gaps: F64 = np.hypot(dx, dy) - near.radius[None, :]
    return gaps


def _clear(gaps: F64, clearance: float) -> bool:
    """Whether a motion (rows: its poses, the first where it starts) keeps `clearance` from every
    obstacle it comes nearer to."""
    if gaps.shape[1] == 0:
        return True
    now, worst = gaps[0], gaps[1:].min(axis=0)
    return not bool(np.any((worst < clearance) & (worst < now - 1e-3) & (now > -INSIDE_M)))


def _sweep_clear(near: Nearby, x: float, angle: float, robot: RobotConfig, clearance: float) -> bool:
    """Whether the footprint, its centre `x` ahead of where it stands, turns by `angle` clear."""
    near = _within(near, x, robot.circumscribed_radius_m + clearance)
    # Steps at which a corner moves half the clearance: nothing slips between two of them.
    n = max(2, math.ceil(abs(angle) * robot.circumscribed_radius_m / (0.5 * clearance)) + 1)
    phi = np.linspace(0.0, angle, n)
    return _clear(_gaps(near, np.full(n, x), phi, robot), clearance)


def _straight_clear(near: Nearby, d: float, robot: RobotConfig, clearance: float) -> bool:
    """Whether the footprint, unturned, moves `d` ahead (back when negative) clear."""
    near = _within(near, 0.5 * d, robot.circumscribed_radius_m + 0.5 * abs(d) + clearance)
    n = max(2, math.ceil(abs(d) / (0.5 * clearance)) + 1)
    return _clear(_gaps(near, np.linspace(0.0, d, n), np.zeros(n), robot), clearance)


def _within(near: Nearby, x: float, reach: float) -> Nearby:
    """The obstacles that come within `reach` of the point `x` ahead of the robot's centre."""
    keep = np.hypot(near.x - x, near.y) - near.radius < reach
    return Nearby(near.x[keep], near.y[keep], near.radius[keep])
