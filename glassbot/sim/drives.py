"""Scripted drives: a world file's `drives` → a time-stamped sequence of true robot poses.

The paper builds its maps with two drives (section 6.2.1): method 1, alongside the glass wall at
30 cm; method 2, towards the wall at 45° from far away, then (after stopping and turning in place)
parallel to it at 30 cm. `glassbot eval` samples these at the laser's scan rate and casts one scan
per pose, with no device in the loop.

The distance is read as robot centre to the pane's centre line (the text says only "with a 30 cm
distance away from it"); with the P3-DX's half width of 0.19 m that leaves 11 cm of clearance along
the pane (its front corners, 0.28 m out, come to 2 cm of it when it meets the pane at 45°), which is
tight but the literal reading. A file can say otherwise with `distance`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Annotated, Literal

import msgspec
import numpy as np
import numpy.typing as npt

from glassbot.types import Pose2D, wrap_angle

Point = tuple[float, float]
Positive = Annotated[float, msgspec.Meta(gt=0)]

SCAN_RATE_HZ = 25.0  # the LMS100's default scan frequency


def check_distinct(a: Point, b: Point, what: str) -> None:
    if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-6:
        raise ValueError(f"{what} has zero length")


class _Drive(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True, tag_field="kind"):
    speed: Positive = 0.2  # m/s
    omega: Positive = 0.5  # rad/s, for turns in place


class _WallDrive(_Drive, frozen=True, kw_only=True):
    wall: tuple[Point, Point]  # the wall's line, start to end (the robot drives in this direction)
    side: Literal["left", "right"]  # which side of that line the robot drives on
    distance: Positive = 0.30  # robot centre to the wall line, metres
    extend: tuple[float, float] = (0.0, 0.0)  # start this far before the wall's start; end past its end

    def __post_init__(self) -> None:
        check_distinct(self.wall[0], self.wall[1], "wall line")


class AlongDrive(_WallDrive, frozen=True, kw_only=True, tag="along"):
    """The paper's method 1: parallel to the glass wall at `distance` (section 6.2.1)."""


class ApproachDrive(_WallDrive, frozen=True, kw_only=True, tag="approach"):
    """The paper's method 2: from `start`, towards the wall at `angle_deg` to it; on reaching
    `distance`, turn in place and continue parallel to it to its end (section 6.2.1)."""

    start: Point
    angle_deg: Annotated[float, msgspec.Meta(gt=0, lt=90)] = 45.0

    def __post_init__(self) -> None:
        super().__post_init__()
        approach_corner(self)  # a ValueError (with its reason) when the geometry cannot be driven


class WaypointDrive(_Drive, frozen=True, kw_only=True, tag="waypoints"):
    """Straight legs through the points, turning in place at each corner."""

    points: Annotated[list[Point], msgspec.Meta(min_length=2)]

    def __post_init__(self) -> None:
        for i in range(len(self.points) - 1):
            check_distinct(self.points[i], self.points[i + 1], f"leg {i}")


DriveSpec = AlongDrive | ApproachDrive | WaypointDrive


def _wall_frame(d: _WallDrive) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The wall's start, its unit direction, the offset to the robot's line, and the wall's length."""
    a = np.array(d.wall[0], dtype=np.float64)
    b = np.array(d.wall[1], dtype=np.float64)
    length = float(np.hypot(*(b - a)))
    u = (b - a) / length
    left = np.array([-u[1], u[0]])
    offset = left * d.distance * (1.0 if d.side == "left" else -1.0)
    return a, u, offset, length


def approach_corner(d: ApproachDrive) -> tuple[Point, float]:
    """Where method 2 meets the line at `distance` from the wall, and the approach heading."""
    a, u, offset, length = _wall_frame(d)
    s = np.array(d.start, dtype=np.float64)
    side_unit = offset / d.distance  # points from the wall to the robot's line
    beyond = float(np.dot(s - (a + offset), side_unit))  # > 0: start is farther out than the line
    if beyond <= 1e-6:
        raise ValueError(
            f"start {d.start} must lie on the {d.side} side of the wall, farther than {d.distance} m from it"
        )
    # Move towards the wall: heading = wall direction turned by angle_deg towards it.
    turn = -1.0 if d.side == "left" else 1.0
    heading = math.atan2(u[1], u[0]) + turn * math.radians(d.angle_deg)
    travel = beyond / math.sin(math.radians(d.angle_deg))
    corner = s + travel * np.array([math.cos(heading), math.sin(heading)])
    along = float(np.dot(corner - a, u))
    if along > length + d.extend[1] - 1e-6:
        raise ValueError("the 45° approach reaches the 30 cm line past the wall's end; start farther back")
    return (float(corner[0]), float(corner[1])), heading


def waypoints(d: DriveSpec) -> list[Point]:
    """The corners of the drive, first to last."""
    if isinstance(d, WaypointDrive):
        return [(float(p[0]), float(p[1])) for p in d.points]
    a, u, offset, length = _wall_frame(d)
    end = a + offset + u * (length + d.extend[1])
    if isinstance(d, AlongDrive):
        begin = a + offset - u * d.extend[0]
        return [(float(begin[0]), float(begin[1])), (float(end[0]), float(end[1]))]
    corner, _ = approach_corner(d)
    return [(float(d.start[0]), float(d.start[1])), corner, (float(end[0]), float(end[1]))]


@dataclass(frozen=True, slots=True)
class Trajectory:
    """True robot poses at times `t` (seconds from the drive's start)."""

    t: npt.NDArray[np.float64]
    x: npt.NDArray[np.float64]
    y: npt.NDArray[np.float64]
    theta: npt.NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def pose(self, i: int) -> Pose2D:
        return Pose2D(float(self.x[i]), float(self.y[i]), float(self.theta[i]))

    def poses(self) -> Iterator[Pose2D]:
        for i in range(len(self)):
            yield self.pose(i)

    def length(self) -> float:
        return float(np.sum(np.hypot(np.diff(self.x), np.diff(self.y))))


def trajectory(d: DriveSpec, rate_hz: float = SCAN_RATE_HZ) -> Trajectory:
    """Sample a drive at `rate_hz`: straight legs at `speed`, turns in place at `omega`.

    The robot starts facing along its first leg; each corner is a stop, a turn in place, and a
    start (as the paper's robot does at the end of its 45° approach).
    """
    if rate_hz <= 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    pts = waypoints(d)
    # Key frames: (time, x, y, theta), piecewise linear between them.
    heading = math.atan2(pts[1][1] - pts[0][1], pts[1][0] - pts[0][0])
    keys: list[tuple[float, float, float, float]] = [(0.0, pts[0][0], pts[0][1], heading)]
    for i in range(1, len(pts)):
        t0, x0, y0, th0 = keys[-1]
        x1, y1 = pts[i]
        leg_heading = math.atan2(y1 - y0, x1 - x0)
        turn = wrap_angle(leg_heading - th0)
        if abs(turn) > 1e-9:
            t0 += abs(turn) / d.omega
            keys.append((t0, x0, y0, th0 + turn))
        t0 += math.hypot(x1 - x0, y1 - y0) / d.speed
        keys.append((t0, x1, y1, th0 + turn))
    kt = np.array([k[0] for k in keys])
    n = math.floor(kt[-1] * rate_hz + 1e-9) + 1
    t = np.arange(n, dtype=np.float64) / rate_hz
    if t[-1] < kt[-1] - 1e-9:
        t = np.append(t, kt[-1])  # end exactly at the last corner
    x = np.interp(t, kt, [k[1] for k in keys])
    y = np.interp(t, kt, [k[2] for k in keys])
    theta = np.interp(t, kt, [k[3] for k in keys])  # unwrapped key frames interpolate the short way
    theta = (theta + math.pi) % (2.0 * math.pi) - math.pi
    return Trajectory(t, x, y, theta)
