"""A differential-drive robot: true pose, odometry pose, acceleration limits, collisions.

Pure and fast (no asyncio, no numpy): the P3-DX emulator drives one, and the world simulation
shares the same instance, passing `collides=lambda pose: world.footprint_collides(pose, robot)`. The defaults
are MobileSim's p3dx model: 1.0 m/s, 1.74 rad/s (100 °/s), accelerating at 0.3 m/s² and braking at
0.6 m/s²; rotation accelerates and brakes at 100 °/s² (the ARCOS FLASH default, which MobileSim
does not document).

Each `step(dt)` is cut into sub-steps of at most `max_substep` seconds. In each, the wheel speeds
move toward the command within the limits, the robot follows the arc of the mean speeds, and a
sub-step whose end pose `collides` is not taken: the robot stands, stalled, with the bumper on its
side of travel pressed, until a command takes it away from the obstacle.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass

from glassbot import log
from glassbot.types import Pose2D, wrap_angle

_log = log.get_logger(__name__)

Collides = Callable[[Pose2D], bool]


@dataclass(frozen=True, slots=True)
class RobotLimits:
    """Speed and acceleration limits (SI). `decel` applies when a speed's magnitude shrinks."""

    max_v: float = 1.0
    max_omega: float = 1.74
    accel: float = 0.3
    decel: float = 0.6
    rot_accel: float = math.radians(100.0)
    rot_decel: float = math.radians(100.0)


@dataclass(frozen=True, slots=True)
class OdometryNoise:
    """Odometry error that grows with the motion, independent of the step size.

    Over a drive of d metres and a turn of a radians the errors have standard deviations of
    `trans` × √d (m) along the path and √(`rot`² a + `drift`² d) (rad) in heading; slip is not modelled.
    """

    trans: float = 0.0  # m / √m
    rot: float = 0.0  # rad / √rad
    drift: float = 0.0  # rad / √m

    @property
    def zero(self) -> bool:
        return self.trans == 0.0 and self.rot == 0.0 and self.drift == 0.0


def _approach(current: float, target: float, accel: float, decel: float, dt: float) -> float:
    """`current` moved toward `target`: at `decel` while its magnitude shrinks, else at `accel`."""
    if current == target:
        return current
    if current * target < 0.0 or abs(target) < abs(current):
        # Braking, through zero if the sign flips; the acceleration past zero waits for the next sub-step.
        step = decel * dt
        if current > target:
            floor = max(target, 0.0) if current > 0.0 else target
            return max(current - step, floor)
        ceil = min(target, 0.0) if current < 0.0 else target
        return min(current + step, ceil)
    step = accel * dt
    return min(current + step, target) if target > current else max(current - step, target)


def _arc(pose: Pose2D, d: float, dtheta: float) -> Pose2D:
    """`pose` moved `d` metres along an arc that turns by `dtheta`."""
    th = pose.theta
    if abs(dtheta) < 1e-9:
        mid = th + dtheta / 2.0
        return Pose2D(pose.x + d * math.cos(mid), pose.y + d * math.sin(mid), wrap_angle(th + dtheta))
    r = d / dtheta
    return Pose2D(
        pose.x + r * (math.sin(th + dtheta) - math.sin(th)),
        pose.y - r * (math.cos(th + dtheta) - math.cos(th)),
        wrap_angle(th + dtheta),
    )


def odometry_step(pose: Pose2D, d: float, dtheta: float, noise: OdometryNoise, rng: random.Random) -> Pose2D:
    """Odometry's pose after the wheels moved `d` metres along an arc turning by `dtheta`, with the
    error `noise` (`OdometryNoise`) drawn from `rng`."""
    if not noise.zero:
        g = rng.gauss
        ad, ath = abs(d), abs(dtheta)
        d += noise.trans * math.sqrt(ad) * g(0.0, 1.0)
        dtheta += noise.rot * math.sqrt(ath) * g(0.0, 1.0) + noise.drift * math.sqrt(ad) * g(0.0, 1.0)
    return _arc(pose, d, dtheta)


class SimRobot:
    """A differential-drive robot with a true pose and its own (optionally noisy) odometry."""

    def __init__(
        self,
        pose: Pose2D | None = None,
        *,
        limits: RobotLimits | None = None,
        noise: OdometryNoise | None = None,
        seed: int = 0,
        collides: Collides | None = None,
        track_m: float = 0.357,  # P3-DX: 2 / DiffConvFactor(0.0056 per mm)
        max_substep: float = 0.01,
    ) -> None:
        self.true_pose = pose if pose is not None else Pose2D()
        self.odom_pose = Pose2D()
        self.limits = limits if limits is not None else RobotLimits()
        self.noise = noise if noise is not None else OdometryNoise()
        self.collides = collides
        self.track_m = track_m
        self.max_substep = max_substep
        self._rng = random.Random(seed)
        self.t = 0.0  # simulated seconds the robot has been stepped through
        self.v = 0.0  # actual speeds, m/s and rad/s
        self.omega = 0.0
        self.cmd_v = 0.0
        self.cmd_omega = 0.0
        self.stalled = False  # in contact: blocked, and still pushing toward the obstacle
        self.bumped_front = False
        self.bumped_rear = False
        self.last_blocked_front = True  # the side of the latest blocked sub-step (kept after it clears)
        self._contact = 0  # +1 against something ahead, -1 behind, 0 free
        self.collisions = 0  # contacts so far (one per contact, however long it lasts)
        self.blocked_steps = 0  # sub-steps refused so far
        self.distance_m = 0.0  # true path length travelled

    # ------------------------------------------------------------------ commands

    def command(self, v: float, omega: float) -> None:
        """New speed setpoints, clamped to the limits; the robot accelerates toward them."""
        lim = self.limits
        self.cmd_v = max(-lim.max_v, min(lim.max_v, v))
        self.cmd_omega = max(-lim.max_omega, min(lim.max_omega, omega))

    def stop_now(self) -> None:
        """An emergency stop: setpoints and speeds zero at once, whatever the deceleration limits."""
        self.cmd_v = self.cmd_omega = 0.0
        self.v = self.omega = 0.0

    def reset_odometry(self, pose: Pose2D | None = None) -> None:
        self.odom_pose = pose if pose is not None else Pose2D()

    @property
    def moving(self) -> bool:
        return self.v != 0.0 or self.omega != 0.0

    def wheel_speeds(self) -> tuple[float, float]:
        """(left, right) wheel speeds in m/s."""
        half = self.omega * self.track_m / 2.0
        return self.v - half, self.v + half

    # ------------------------------------------------------------------ time

    def advance_to(self, t: float) -> None:
        """Step up to simulated time `t` (no-op if the robot is already there)."""
        if t > self.t:
            self.step(t - self.t)

    def step(self, dt: float) -> None:
        if dt <= 0.0:
            return
        n = max(1, math.ceil(dt / self.max_substep - 1e-9))
        h = dt / n
        for _ in range(n):
            self._substep(h)
        self.t += dt

    def _substep(self, h: float) -> None:
        lim = self.limits
        v0, w0 = self.v, self.omega
        v1 = _approach(v0, self.cmd_v, lim.accel, lim.decel, h)
        w1 = _approach(w0, self.cmd_omega, lim.rot_accel, lim.rot_decel, h)
        d = (v0 + v1) / 2.0 * h
        dth = (w0 + w1) / 2.0 * h
        if d == 0.0 and dth == 0.0:
            self.v, self.omega = v1, w1
            self._end_contact_unless_pushing()
            return
        candidate = _arc(self.true_pose, d, dth)
        if self.collides is not None and self.collides(candidate):
            self._block(1 if (v1 if v1 != 0.0 else self.cmd_v) >= 0.0 else -1)
            return
        self.true_pose = candidate
        self.v, self.omega = v1, w1
        self.distance_m += abs(d)
        self._end_contact_unless_pushing()
        self._integrate_odometry(d, dth)

    def _block(self, direction: int) -> None:
        # Stalled wheels: no motion, no odometry, speeds to zero.
        self.v = self.omega = 0.0
        self.blocked_steps += 1
        if self._contact != direction:
            self.collisions += 1
            p = self.true_pose
            _log.info("robot collided", x=round(p.x, 3), y=round(p.y, 3), theta=round(p.theta, 3))
        self._contact = direction
        self.last_blocked_front = direction > 0
        self._report_contact()

    def _end_contact_unless_pushing(self) -> None:
        """A contact lasts while the command still pushes toward the obstacle (creeping up to it
        included); it ends when the robot backs off, turns on the spot or is told to stop."""
        if self._contact and self.cmd_v * self._contact <= 0.0:
            self._contact = 0
            self._report_contact()

    def _report_contact(self) -> None:
        self.stalled = self._contact != 0
        self.bumped_front = self._contact > 0
        self.bumped_rear = self._contact < 0

    def _integrate_odometry(self, d: float, dth: float) -> None:
        self.odom_pose = odometry_step(self.odom_pose, d, dth, self.noise, self._rng)
