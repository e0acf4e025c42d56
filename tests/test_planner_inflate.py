"""Inflation grows blocked cells by a Euclidean disk (centre to centre, ≤ r), not a square."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from glassbot.config import PlannerConfig, RobotConfig
from glassbot.planner import disk_offsets, inflate, inflation_radius_cells
from tests.planner_reference import inflated, random_grid


def _one_blocked_cell(size: int = 11) -> np.ndarray:
    grid = np.zeros((size, size), dtype=np.bool_)
    grid[size // 2, size // 2] = True
    return grid


def _inflated_offsets(radius: float) -> set[tuple[int, int]]:
    out = inflate(_one_blocked_cell(), radius)
    return {(int(r) - 5, int(c) - 5) for r, c in zip(*np.nonzero(out), strict=True)}


def test_a_cell_at_exactly_r_is_inflated_and_one_at_r_plus_epsilon_is_not() -> None:
    assert (0, 2) in _inflated_offsets(2.0)  # distance exactly 2
    assert (0, 2) not in _inflated_offsets(2.0 - 1e-6)  # distance r + 1e-6
    assert (1, 2) in _inflated_offsets(math.sqrt(5))
    assert (1, 2) not in _inflated_offsets(math.sqrt(5) - 1e-6)


def test_the_disk_is_round_not_square() -> None:
    cells = _inflated_offsets(2.5)
    assert (2, 1) in cells  # √5 ≈ 2.24
    assert (2, 2) not in cells  # √8 ≈ 2.83: a square of half-width 2 would hold it
    assert cells == {(dr, dc) for dr in range(-3, 4) for dc in range(-3, 4) if dr * dr + dc * dc <= 6.25}


def test_metres_to_cells_keeps_exact_distances_exact() -> None:
    # 0.45 / 0.15 = 3.0000000000000004 and 0.3 / 0.15 = 2.0: a cell at exactly the radius is inside.
    assert (0, 3) in _inflated_offsets(0.45 / 0.15)
    assert (1, 3) not in _inflated_offsets(0.45 / 0.15)
    assert (0, 2) in _inflated_offsets(0.3 / 0.15)
    assert (0, 2) not in _inflated_offsets((0.3 - 1e-7) / 0.15)
    # A robot whose circumscribed radius is 0.40 m (0.64 x 0.48 m, turning in its middle), 5 cm margin.
    square = RobotConfig(length_m=0.64, width_m=0.48, front_m=0.32)
    assert square.circumscribed_radius_m == pytest.approx(0.40)
    r = inflation_radius_cells(PlannerConfig(mode="paper", margin_m=0.05), square, 0.15)
    assert (0, 3) in _inflated_offsets(r)


def test_p3dx_default_radius_in_cells() -> None:
    cfg, robot = PlannerConfig(mode="paper"), RobotConfig()
    # The rear corners: 0.245 m behind the axle, 0.1905 m to the side.
    assert robot.circumscribed_radius_m == pytest.approx(0.3104, abs=1e-4)
    assert robot.inscribed_radius_m == pytest.approx(0.1905)
    assert inflation_radius_cells(cfg, robot, 0.15) == pytest.approx((0.3104 + cfg.margin_m) / 0.15, abs=1e-3)


def test_disk_offsets_are_the_same_disk() -> None:
    dr, dc = disk_offsets(2.5)
    assert set(zip(dr.tolist(), dc.tolist(), strict=True)) == _inflated_offsets(2.5)


def test_zero_radius_changes_nothing_and_a_negative_one_is_refused() -> None:
    grid = random_grid(1, (9, 9), 0.3)
    np.testing.assert_array_equal(inflate(grid, 0.0), grid)
    with pytest.raises(ValueError, match="radius"):
        inflate(grid, -1.0)


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    h=st.integers(1, 18),
    w=st.integers(1, 18),
    density=st.floats(0.0, 0.6),
    radius=st.floats(0.0, 4.5),
)
def test_inflation_equals_brute_force_distances(
    seed: int, h: int, w: int, density: float, radius: float
) -> None:
    blocked = random_grid(seed, (h, w), density)
    np.testing.assert_array_equal(inflate(blocked, radius), inflated(blocked, radius))
