"""Recent odometry poses, to ask "where was the robot when this scan was taken?"."""

from __future__ import annotations

import bisect
import math
from collections import deque

from glassbot.types import Pose2D, wrap_angle


class PoseBuffer:
    """A time-ordered window of (stamp, pose); `pose_at(t)` interpolates, angle wrap included.

    Outside the window it extrapolates from the nearest two poses by at most `max_extrapolation`
    seconds and returns None beyond that, so a stale odometry stream cannot place a scan.
    """

    def __init__(self, window: float = 2.0, max_extrapolation: float = 0.25) -> None:
        self.window = window
        self.max_extrapolation = max_extrapolation
        self._stamps: deque[float] = deque()
        self._poses: deque[Pose2D] = deque()

    def __len__(self) -> int:
        return len(self._stamps)

    def add(self, stamp: float, pose: Pose2D) -> None:
        if self._stamps and stamp <= self._stamps[-1]:
            return  # out of order or duplicate: keep the buffer monotone
        self._stamps.append(stamp)
        self._poses.append(pose)
        while len(self._stamps) > 2 and self._stamps[0] < stamp - self.window:
            self._stamps.popleft()
            self._poses.popleft()

    def latest(self) -> tuple[float, Pose2D] | None:
        return (self._stamps[-1], self._poses[-1]) if self._stamps else None

    def pose_at(self, t: float) -> Pose2D | None:
        n = len(self._stamps)
        if n == 0:
            return None
        if n == 1:
            return self._poses[0] if abs(t - self._stamps[0]) <= self.max_extrapolation else None
        if t < self._stamps[0] - self.max_extrapolation or t > self._stamps[-1] + self.max_extrapolation:
            return None
        i = bisect.bisect_left(self._stamps, t)
        i = min(max(i, 1), n - 1)  # interpolate inside, extrapolate from the end pair outside
        t0, t1 = self._stamps[i - 1], self._stamps[i]
        p0, p1 = self._poses[i - 1], self._poses[i]
        f = (t - t0) / (t1 - t0)
        dtheta = wrap_angle(p1.theta - p0.theta)
        return Pose2D(p0.x + f * (p1.x - p0.x), p0.y + f * (p1.y - p0.y), wrap_angle(p0.theta + f * dtheta))


def moved(a: Pose2D, b: Pose2D, threshold_m: float, threshold_rad: float) -> bool:
    """Whether the robot moved between two poses, beyond odometry noise."""
    return (
        math.hypot(b.x - a.x, b.y - a.y) > threshold_m or abs(wrap_angle(b.theta - a.theta)) > threshold_rad
    )
