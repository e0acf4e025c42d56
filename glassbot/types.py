"""The values that cross module boundaries: scans, poses, odometry.

Units are SI past the codecs (metres, radians, seconds); angles are counter-clockwise with
0 = robot forward (ROS REP 103). Stamps are host monotonic seconds (`time.monotonic()`, or the
simulation clock, which stands in for it).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float32]
UInt16Array = npt.NDArray[np.uint16]


def wrap_angle(a: float) -> float:
    """The angle in [-π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Pose2D:
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def compose(self, other: Pose2D) -> Pose2D:
        """`other` (given in this pose's frame) expressed in the parent frame: self ⊕ other."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )

    def inverse(self) -> Pose2D:
        """The parent frame seen from this pose: ``p.inverse().compose(q)`` is q in p's frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.theta))

    def distance_to(self, other: Pose2D) -> float:
        return math.hypot(other.x - self.x, other.y - self.y)


@dataclass(frozen=True, slots=True)
class LaserScan:
    """One sweep, in the robot frame.

    `ranges[i]` is the range of beam i at angle `angle_min + i * angle_increment`, in metres,
    0.0 where the device reported no echo. `stamp` is the host time of the first beam.
    """

    ranges: FloatArray
    angle_min: float
    angle_increment: float
    stamp: float
    intensities: UInt16Array | None = None
    scan_counter: int = 0
    telegram_counter: int = 0
    device_status: int = 0
    # Seconds between two beams (0 when unknown); lets a consumer de-skew a scan taken while moving.
    time_increment: float = 0.0
    # Seconds between two scans, from the telegram (0 when unknown).
    scan_period: float = 0.0

    @property
    def angle_max(self) -> float:
        return self.angle_min + (len(self.ranges) - 1) * self.angle_increment

    def angles(self) -> npt.NDArray[np.float64]:
        return self.angle_min + np.arange(len(self.ranges), dtype=np.float64) * self.angle_increment


@dataclass(frozen=True, slots=True)
class Odometry:
    """The base's state from one SIP, in the odometry frame."""

    pose: Pose2D
    v: float  # m/s, forward
    omega: float  # rad/s, counter-clockwise
    stamp: float
    motors_enabled: bool = False
    stalled: bool = False
    # One bool per bumper segment, front then rear; empty when the robot has none.
    bumpers: tuple[bool, ...] = field(default_factory=tuple)
    battery_v: float = 0.0

    @property
    def bumped(self) -> bool:
        return any(self.bumpers)


# A driver's tap on its wire: (direction, bytes, host monotonic stamp). "rx" is a read as received,
# "tx" a write as sent; the base also reports "expire" (it gave up a stalled partial packet here).
# The recorder stores these so that `glassbot replay` can run them through the codecs again.
RawTap = Callable[[str, bytes, float], None]
