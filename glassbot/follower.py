"""Waypoint following for a differential drive: rotate in place, then drive with heading correction.

Pure: `command(pose, dt)` turns the current pose into (v, ω) for the next period, slowing near
waypoints and the goal and respecting the configured speed and acceleration limits. Given `room`
(what the footprint's corners have room for: glassbot/turning.py), a turn in place goes the way
it allows: the long way round, after a creep straight ahead or back, or not at all (`held`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

from glassbot.config import FollowerConfig
from glassbot.turning import CREEP_MAX_M, CREEP_V_M_S, Choice, Move
from glassbot.types import Pose2D, wrap_angle

# Gain of the heading controller (rad/s per rad of error), and the least forward speed while driving,
# below which a P3-DX barely overcomes its own friction.
HEADING_GAIN = 1.5
MIN_DRIVE_V = 0.05


# Which way a turn in place to face a point (robot frame, m) has room to go (turning.choose, bound
# to what lies near the robot), given what it is doing already (None: nothing yet).
Room = Callable[[tuple[float, float], Choice | None], Choice]


@dataclass(frozen=True, slots=True)
class Command:
    v: float
    omega: float
    arrived: bool = False
    creeping: bool = False  # straight ahead or back, slowly, to find room to turn: not the path
    held: bool = False  # a turn in place is due and has no room either way: the robot holds


class Follower:
    def __init__(self, cfg: FollowerConfig) -> None:
        self.cfg = cfg
        self._waypoints: list[tuple[float, float]] = []
        self._index = 0
        self._v = 0.0
        self._omega = 0.0
        self._going: Choice | None = None  # the last turn in place `room` chose
        self._creep_from: tuple[float, float] | None = None  # where the creep before it began

    def set_path(self, waypoints: list[tuple[float, float]]) -> None:
        """A new path (the first waypoint may be the start; it is skipped once reached)."""
        self._waypoints = list(waypoints)
        self._index = 0

    @property
    def waypoints_left(self) -> list[tuple[float, float]]:
        return self._waypoints[self._index :]

    def distance_left(self, pose: Pose2D) -> float:
        left = self.waypoints_left
        if not left:
            return 0.0
        total = math.hypot(left[0][0] - pose.x, left[0][1] - pose.y)
        for (ax, ay), (bx, by) in itertools.pairwise(left):
            total += math.hypot(bx - ax, by - ay)
        return total

    def distance_to_target(self, pose: Pose2D) -> float:
        """How far the waypoint the robot drives to now is (inf without a path)."""
        if self._index >= len(self._waypoints):
            return math.inf
        tx, ty = self._waypoints[self._index]
        return math.hypot(tx - pose.x, ty - pose.y)

    def reset_motion(self) -> None:
        """The robot was stopped by someone else (safety): ramp up again from rest."""
        self._v = 0.0
        self._omega = 0.0
        self._going = None

    def stop_forward(self) -> None:
        """Forward motion was refused (an obstacle ahead) but the turn was not: the turn keeps its
        pace. Reset with the rest, it would start from rest at every scan (0.06 rad/s at 25 Hz), and a
        robot whose box clips a jamb would take seconds to face the doorway it is meant to pass."""
        self._v = 0.0

    def turn_in_place(self, pose: Pose2D, dt: float, room: Room | None = None) -> Command:
        """Turn towards the waypoint driven to, without moving forward (but for a creep: `room`)."""
        if self._index >= len(self._waypoints):
            return self._limited(0.0, 0.0, dt)
        return self._turn(pose, self._heading(pose), dt, room)

    def heading_error(self, pose: Pose2D) -> float:
        """How far the robot is turned from the waypoint it drives to (rad, absolute; 0 without one)."""
        if self._index >= len(self._waypoints):
            return 0.0
        return abs(self._heading(pose)[0])

    def _turn(self, pose: Pose2D, heading: tuple[float, float], dt: float, room: Room | None) -> Command:
        """Turn in place towards the waypoint (`heading`: the error and the rate that corrects it),
        the way `room` allows."""
        error, omega = heading
        if room is None:
            return self._limited(0.0, omega, dt)
        tx, ty = self._waypoints[self._index]
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = tx - pose.x, ty - pose.y
        choice = room((c * dx + s * dy, -s * dx + c * dy), self._going)
        if choice.move is Move.CREEP:
            # One creep per turn, however often it stops and starts: never a walk.
            self._creep_from = self._creep_from or (pose.x, pose.y)
            if math.dist(self._creep_from, (pose.x, pose.y)) >= CREEP_MAX_M:
                choice = Choice(Move.BLOCKED)
        else:
            self._creep_from = None
        self._going = choice
        if choice.move is Move.TURN:
            if choice.long_way(error):  # far from the waypoint's heading
                omega = choice.sign * self.cfg.max_omega_rad_s
            return self._limited(0.0, omega, dt)
        if choice.move is Move.CREEP:
            # Straight: stop turning first (the corners would sweep on while it creeps).
            v = choice.sign * CREEP_V_M_S if self._omega == 0.0 else 0.0
            crept = self._limited(v, 0.0, dt)
            return Command(crept.v, crept.omega, creeping=True)
        self.reset_motion()
        return Command(0.0, 0.0, held=True)

    def _heading(self, pose: Pose2D) -> tuple[float, float]:
        """The heading error to the waypoint driven to (rad), and the turn rate that corrects it."""
        tx, ty = self._waypoints[self._index]
        error = wrap_angle(math.atan2(ty - pose.y, tx - pose.x) - pose.theta)
        omega = max(-self.cfg.max_omega_rad_s, min(self.cfg.max_omega_rad_s, HEADING_GAIN * error))
        return error, omega

    def command(self, pose: Pose2D, dt: float, room: Room | None = None) -> Command:
        cfg = self.cfg
        # Skip the waypoints already reached; the last one (the goal) has its own tolerance.
        while self._index < len(self._waypoints) - 1:
            wx, wy = self._waypoints[self._index]
            if math.hypot(wx - pose.x, wy - pose.y) > cfg.waypoint_tolerance_m:
                break
            self._index += 1
        if not self._waypoints:
            return self._limited(0.0, 0.0, dt, arrived=True)
        gx, gy = self._waypoints[-1]
        if (
            self._index == len(self._waypoints) - 1
            and math.hypot(gx - pose.x, gy - pose.y) <= cfg.goal_tolerance_m
        ):
            return self._limited(0.0, 0.0, dt, arrived=True)

        tx, ty = self._waypoints[self._index]
        error, omega = self._heading(pose)
        if abs(error) > cfg.rotate_in_place_rad:
            return self._turn(pose, (error, omega), dt, room)
        # Slow down approaching the waypoint (the robot must turn there) and the goal; never faster
        # than it can stop within the remaining distance.
        to_target = math.hypot(tx - pose.x, ty - pose.y)
        v = cfg.max_v_m_s * min(1.0, to_target / cfg.slow_radius_m)
        v = min(v, math.sqrt(2.0 * cfg.accel_m_s2 * max(0.0, self.distance_left(pose))))
        v *= max(0.0, math.cos(error))  # turn first when the error is large
        v = max(MIN_DRIVE_V, v)
        self._going = self._creep_from = None  # driving, not turning on the spot
        return self._limited(v, omega, dt)

    def _limited(self, v: float, omega: float, dt: float, arrived: bool = False) -> Command:
        dv = self.cfg.accel_m_s2 * dt
        dw = self.cfg.alpha_rad_s2 * dt
        self._v = max(self._v - dv, min(self._v + dv, v))
        self._omega = max(self._omega - dw, min(self._omega + dw, omega))
        return Command(self._v, self._omega, arrived)
