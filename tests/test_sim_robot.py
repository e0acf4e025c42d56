"""The simulated differential-drive robot: limits, kinematics, odometry noise, collisions."""

from __future__ import annotations

import math
import statistics

import pytest

from glassbot.sim.robot import OdometryNoise, RobotLimits, SimRobot
from glassbot.types import Pose2D


def test_it_accelerates_and_brakes_at_the_mobilesim_p3dx_rates() -> None:
    robot = SimRobot()
    robot.command(0.9, 0.0)
    robot.step(1.0)
    assert robot.v == pytest.approx(0.3)  # 0.3 m/s²
    assert robot.true_pose.x == pytest.approx(0.15)  # ½ a t²
    robot.step(2.0)
    assert robot.v == pytest.approx(0.9)
    robot.command(0.0, 0.0)
    robot.step(1.0)
    assert robot.v == pytest.approx(0.3)  # braking at 0.6 m/s²
    robot.step(1.0)
    assert robot.v == 0.0 and not robot.moving


def test_reversing_brakes_through_zero_before_accelerating_backwards() -> None:
    robot = SimRobot()
    robot.v = robot.cmd_v = 0.6
    robot.command(-0.3, 0.0)
    robot.step(1.0)  # 1 s of braking at 0.6 m/s² reaches zero
    assert robot.v == pytest.approx(0.0, abs=0.01)
    robot.step(1.0)
    assert robot.v == pytest.approx(-0.3)


def test_commands_are_clamped_to_the_limits() -> None:
    robot = SimRobot()
    robot.command(5.0, -9.0)
    assert (robot.cmd_v, robot.cmd_omega) == (1.0, -1.74)
    robot.step(10.0)
    assert (robot.v, robot.omega) == pytest.approx((1.0, -1.74))


def test_a_constant_arc_is_a_circle() -> None:
    robot = SimRobot(limits=RobotLimits(accel=100.0, rot_accel=100.0))
    robot.command(0.5, 0.5)  # radius 1 m
    robot.step(0.01)
    robot.true_pose = robot.odom_pose = Pose2D()
    robot.step(2 * math.pi / 0.5)
    p = robot.true_pose
    assert (p.x, p.y) == pytest.approx((0.0, 0.0), abs=1e-3)
    robot.step(math.pi / 0.5)  # half a turn: the far side of the circle
    assert (robot.true_pose.x, robot.true_pose.y) == pytest.approx((0.0, 2.0), abs=1e-3)


def test_without_noise_odometry_is_the_truth_and_with_it_drifts_reproducibly() -> None:
    def drive(seed: int, noise: OdometryNoise | None) -> SimRobot:
        robot = SimRobot(noise=noise, seed=seed)
        robot.command(0.5, 0.2)
        robot.step(20.0)
        return robot

    clean = drive(0, None)
    assert clean.odom_pose == clean.true_pose
    noise = OdometryNoise(trans=0.02, rot=0.02, drift=0.01)
    a, b, c = drive(1, noise), drive(1, noise), drive(2, noise)
    assert a.odom_pose == b.odom_pose  # seeded
    assert a.odom_pose != c.odom_pose
    assert a.true_pose == clean.true_pose  # noise touches the odometry only
    assert 0.0 < a.odom_pose.distance_to(a.true_pose) < 1.0


def test_odometry_noise_does_not_depend_on_the_step_size() -> None:
    noise = OdometryNoise(trans=0.05)

    def spread(substep: float) -> float:
        errors = []
        for seed in range(60):
            robot = SimRobot(noise=noise, seed=seed, max_substep=substep)
            robot.v = robot.cmd_v = 1.0
            robot.step(4.0)
            errors.append(robot.odom_pose.x - robot.true_pose.x)
        return statistics.pstdev(errors)

    fine, coarse = spread(0.002), spread(0.05)
    expected = 0.05 * math.sqrt(4.0)  # σ √d over 4 m
    assert fine == pytest.approx(expected, rel=0.4)
    assert coarse == pytest.approx(expected, rel=0.4)


def test_a_collision_stops_the_robot_stalled_with_the_front_bumper_once_per_contact() -> None:
    robot = SimRobot(collides=lambda pose: pose.x > 1.0)
    robot.command(0.5, 0.0)
    robot.step(10.0)
    assert robot.true_pose.x <= 1.0 and robot.true_pose.x > 0.99
    assert robot.stalled and robot.bumped_front and not robot.bumped_rear
    assert robot.collisions == 1 and robot.blocked_steps > 100
    odom_x = robot.odom_pose.x
    robot.step(1.0)  # still pushing: the wheels stall, odometry does not creep
    assert robot.odom_pose.x == odom_x and robot.collisions == 1

    robot.command(-0.3, 0.0)  # back away: the contact ends
    robot.step(1.0)
    assert not robot.stalled and robot.true_pose.x < 1.0
    robot.command(0.5, 0.0)
    robot.step(5.0)
    assert robot.collisions == 2


def test_backing_into_something_presses_the_rear_bumper() -> None:
    robot = SimRobot(collides=lambda pose: pose.x < -0.2)
    robot.command(-0.3, 0.0)
    robot.step(3.0)
    assert robot.stalled and robot.bumped_rear and not robot.bumped_front
    assert robot.true_pose.x >= -0.2


def test_stop_now_and_advance_to() -> None:
    robot = SimRobot()
    robot.command(0.5, 0.5)
    robot.advance_to(2.0)
    assert robot.t == 2.0 and robot.moving
    robot.advance_to(1.0)  # the past: nothing happens
    assert robot.t == 2.0
    robot.stop_now()
    assert not robot.moving and (robot.cmd_v, robot.cmd_omega) == (0.0, 0.0)
    x = robot.true_pose.x
    robot.advance_to(3.0)
    assert robot.true_pose.x == x


def test_wheel_speeds_follow_the_track() -> None:
    robot = SimRobot()
    robot.v, robot.omega = 0.2, 1.0
    left, right = robot.wheel_speeds()
    assert (left, right) == pytest.approx((0.2 - 0.357 / 2, 0.2 + 0.357 / 2))
