"""The follower drives a simulated unicycle to its goal within its limits."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import pytest

from glassbot.config import FollowerConfig
from glassbot.follower import Follower
from glassbot.turning import CREEP_MAX_M, CREEP_V_M_S, Choice, Move
from glassbot.types import Pose2D, wrap_angle


def _drive(
    f: Follower, pose: Pose2D, dt: float = 0.04, steps: int = 3000
) -> tuple[Pose2D, list[tuple[float, float]]]:
    cmds: list[tuple[float, float]] = []
    for _ in range(steps):
        c = f.command(pose, dt)
        cmds.append((c.v, c.omega))
        if c.arrived:
            break
        th = pose.theta + c.omega * dt
        pose = Pose2D(pose.x + c.v * dt * math.cos(th), pose.y + c.v * dt * math.sin(th), wrap_angle(th))
    return pose, cmds


def test_reaches_goal_through_waypoints_within_limits() -> None:
    cfg = FollowerConfig()
    f = Follower(cfg)
    f.set_path([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (-0.5, 1.5)])
    end, cmds = _drive(f, Pose2D(0.0, 0.0, 0.0))
    assert math.hypot(end.x + 0.5, end.y - 1.5) <= cfg.goal_tolerance_m
    assert max(abs(v) for v, _ in cmds) <= cfg.max_v_m_s + 1e-9
    assert max(abs(w) for _, w in cmds) <= cfg.max_omega_rad_s + 1e-9
    dv = [abs(b[0] - a[0]) for a, b in itertools.pairwise(cmds)]
    assert max(dv) <= cfg.accel_m_s2 * 0.04 + 1e-9


def test_rotates_in_place_when_heading_error_is_large() -> None:
    f = Follower(FollowerConfig())
    f.set_path([(-2.0, 0.0)])
    for _ in range(5):
        c = f.command(Pose2D(0.0, 0.0, 0.0), 0.04)
        assert c.v == 0.0
        assert c.omega != 0.0


def test_slows_near_the_goal() -> None:
    cfg = FollowerConfig()
    far, near = Follower(cfg), Follower(cfg)
    far.set_path([(5.0, 0.0)])
    near.set_path([(0.2, 0.0)])
    for _ in range(200):  # long enough to reach cruising speed
        v_far = far.command(Pose2D(), 0.04).v
        v_near = near.command(Pose2D(), 0.04).v
    assert v_far == pytest.approx(cfg.max_v_m_s)
    assert v_near <= 0.5 * v_far


def test_empty_path_is_arrived_and_still() -> None:
    f = Follower(FollowerConfig())
    c = f.command(Pose2D(), 0.04)
    assert c.arrived
    assert (c.v, c.omega) == (0.0, 0.0)


def test_held_from_driving_forward_it_faces_its_waypoint_at_the_turns_full_pace() -> None:
    # A waypoint 17° to the right: under rotate_in_place_rad, so the follower would drive and turn.
    # An obstacle ahead (a jamb clipped by the box) refuses forward motion scan after scan, as the
    # daemon does: the robot turns in place at the heading controller's pace and faces the waypoint
    # within 1.5 s of simulated time (ramping up from rest at every scan it took 4.3 s).
    cfg = FollowerConfig()
    f = Follower(cfg)
    f.set_path([(1.0, -0.3)])
    pose, dt, scans = Pose2D(0.0, 0.0, 0.0), 0.04, 0
    target = math.atan2(-0.3, 1.0)
    while abs(wrap_angle(target - pose.theta)) > math.radians(2.0) and scans < 250:
        f.command(pose, dt)  # what the daemon asks first
        f.stop_forward()
        c = f.turn_in_place(pose, dt)
        assert c.v == 0.0
        pose = Pose2D(pose.x, pose.y, wrap_angle(pose.theta + c.omega * dt))
        scans += 1
    assert scans * dt < 2.0, f"{scans * dt:.1f} s to face the waypoint"


def _room(move: Move, sign: float = 0.0) -> Callable[[tuple[float, float], Choice | None], Choice]:
    """A `room` that always answers the same: what turning.choose would say of some surroundings."""
    return lambda target, going: Choice(move, sign)


def test_a_turn_with_room_only_the_long_way_goes_the_long_way() -> None:
    f = Follower(FollowerConfig())
    f.set_path([(0.0, -2.0)])  # 90° to the right
    for _ in range(10):
        c = f.command(Pose2D(), 0.04, _room(Move.TURN, +1.0))
    assert c.v == 0.0 and c.omega > 0.0  # turning left, the long way round


def test_a_creep_stops_the_turn_first_then_goes_straight_slowly() -> None:
    f = Follower(FollowerConfig())
    f.set_path([(0.0, -2.0)])
    for _ in range(10):  # turning right at pace
        f.command(Pose2D(), 0.04)
    cmds = [f.command(Pose2D(), 0.04, _room(Move.CREEP, +1.0)) for _ in range(40)]
    assert all(c.creeping for c in cmds)
    moving = [c for c in cmds if c.v != 0.0]
    assert moving and all(c.omega == 0.0 for c in moving)  # straight, once the turn has stopped
    assert cmds[0].v == 0.0 and cmds[0].omega < 0.0  # still stopping the turn
    assert max(c.v for c in cmds) == pytest.approx(CREEP_V_M_S)


def test_a_creep_ends_after_creep_max_m_however_often_it_restarts_and_the_robot_holds() -> None:
    f = Follower(FollowerConfig())
    f.set_path([(0.0, -2.0)])
    creep = _room(Move.CREEP, +1.0)
    x, held = 0.0, False
    for step in range(400):
        c = f.command(Pose2D(x, 0.0, 0.0), 0.04, creep)
        if c.held:
            held = True
            break
        x += c.v * 0.04
        if step % 20 == 19:
            f.reset_motion()  # a hold in between (the box, a stale scan): the creep starts again
    assert held and x == pytest.approx(CREEP_MAX_M, abs=0.01)


def test_no_room_either_way_holds_the_robot() -> None:
    f = Follower(FollowerConfig())
    f.set_path([(0.0, -2.0)])
    c = f.command(Pose2D(), 0.04, _room(Move.BLOCKED))
    assert c.held and (c.v, c.omega) == (0.0, 0.0)
