from __future__ import annotations

import math

import pytest

from glassbot.pose_buffer import PoseBuffer, moved
from glassbot.types import Pose2D


def test_interpolates_position_and_heading_across_the_wrap() -> None:
    b = PoseBuffer()
    b.add(1.0, Pose2D(0.0, 0.0, math.pi - 0.1))
    b.add(2.0, Pose2D(1.0, 2.0, -math.pi + 0.1))
    p = b.pose_at(1.5)
    assert p is not None
    assert (p.x, p.y) == pytest.approx((0.5, 1.0))
    assert abs(abs(p.theta) - math.pi) < 1e-9  # through ±π, not through 0


def test_extrapolates_a_little_then_refuses() -> None:
    b = PoseBuffer(max_extrapolation=0.2)
    b.add(1.0, Pose2D(0.0, 0.0, 0.0))
    b.add(1.1, Pose2D(0.1, 0.0, 0.0))
    p = b.pose_at(1.2)
    assert p is not None
    assert p.x == pytest.approx(0.2)
    assert b.pose_at(1.5) is None
    assert b.pose_at(0.5) is None


def test_empty_and_out_of_order() -> None:
    b = PoseBuffer()
    assert b.pose_at(0.0) is None
    b.add(2.0, Pose2D(1.0, 0.0, 0.0))
    b.add(1.0, Pose2D(9.0, 0.0, 0.0))  # ignored
    assert len(b) == 1
    assert b.pose_at(2.1) == Pose2D(1.0, 0.0, 0.0)


def test_window_drops_old_poses() -> None:
    b = PoseBuffer(window=1.0)
    for i in range(50):
        b.add(i * 0.1, Pose2D(i * 0.1, 0.0, 0.0))
    assert len(b) <= 12


def test_moved_thresholds() -> None:
    a = Pose2D(0.0, 0.0, 0.0)
    assert not moved(a, Pose2D(0.005, 0.0, 0.005), 0.01, 0.01)
    assert moved(a, Pose2D(0.02, 0.0, 0.0), 0.01, 0.01)
    assert moved(a, Pose2D(0.0, 0.0, 0.02), 0.01, 0.01)


def test_pose_inverse_undoes_compose() -> None:
    from glassbot.types import Pose2D

    a = Pose2D(1.0, -2.0, 2.5)
    b = Pose2D(0.3, 0.4, -1.0)
    back = a.inverse().compose(a.compose(b))
    assert (back.x, back.y, back.theta) == pytest.approx((b.x, b.y, b.theta))
    origin = a.compose(a.inverse())
    assert (origin.x, origin.y, origin.theta) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
