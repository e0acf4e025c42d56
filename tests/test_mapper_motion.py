"""Alg. 1 line 8 from noisy odometry: when the robot counts as moved."""

from __future__ import annotations

import numpy as np

from glassbot.mapper import MotionGate
from glassbot.types import Pose2D


def test_jitter_never_counts_and_a_slow_drive_adds_up() -> None:
    gate = MotionGate(0.01, 0.01, count_rotation=True)
    rng = np.random.default_rng(3)
    assert gate(Pose2D()) is False  # the first pose has nothing to compare with
    jitter = [gate(Pose2D(*rng.normal(0.0, 0.002, 2), float(rng.normal(0.0, 0.002)))) for _ in range(100)]
    assert not any(jitter)
    # 4 mm per scan, below the tolerance each time: every third scan counts.
    slow = [gate(Pose2D(0.004 * k, 0.0, 0.0)) for k in range(1, 13)]
    assert slow.count(True) == 4
    assert slow[2] and not slow[0] and not slow[1]


def test_turning_on_the_spot_counts_only_if_rotation_does() -> None:
    spin = [Pose2D(0.0, 0.0, 0.05 * k) for k in range(10)]
    with_rotation = MotionGate(0.01, 0.01, count_rotation=True)
    without = MotionGate(0.01, 0.01, count_rotation=False)
    assert sum(with_rotation(p) for p in spin) == 9
    assert sum(without(p) for p in spin) == 0
