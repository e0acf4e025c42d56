"""The wavefront of Algorithm 3 is an exact 4-connected BFS from the goal (int32, -1 unreachable)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from glassbot.errors import GlassbotError
from glassbot.planner import PlanError, wavefront
from tests.planner_reference import bfs_costs, random_grid


@settings(max_examples=300, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    h=st.integers(1, 24),
    w=st.integers(1, 24),
    density=st.floats(0.0, 0.7),
    data=st.data(),
)
def test_costs_equal_a_plain_bfs(seed: int, h: int, w: int, density: float, data: st.DataObject) -> None:
    blocked = random_grid(seed, (h, w), density)
    goal = (data.draw(st.integers(0, h - 1)), data.draw(st.integers(0, w - 1)))
    blocked[goal] = False
    costs = wavefront(blocked, goal)
    assert costs.dtype == np.int32
    assert costs.shape == (h, w)
    np.testing.assert_array_equal(costs, bfs_costs(blocked, goal))


def test_open_grid_costs_are_manhattan_distances() -> None:
    costs = wavefront(np.zeros((7, 9), dtype=np.bool_), (2, 5))
    rows, cols = np.indices((7, 9))
    np.testing.assert_array_equal(costs, np.abs(rows - 2) + np.abs(cols - 5))


def test_cells_behind_a_closed_wall_are_unreachable() -> None:
    blocked = np.zeros((6, 6), dtype=np.bool_)
    blocked[:, 3] = True
    costs = wavefront(blocked, (0, 0))
    assert (costs[:, 4:] == -1).all()
    assert (costs[:, 3] == -1).all()
    assert (costs[:, :3] >= 0).all()


def test_a_blocked_goal_is_an_error() -> None:
    blocked = np.zeros((4, 4), dtype=np.bool_)
    blocked[1, 1] = True
    with pytest.raises(PlanError, match=r"goal cell \(1, 1\) is blocked") as err:
        wavefront(blocked, (1, 1))
    assert isinstance(err.value, GlassbotError)


def test_a_goal_outside_the_grid_is_an_error() -> None:
    with pytest.raises(ValueError, match="outside the 4 x 5 grid"):
        wavefront(np.zeros((4, 5), dtype=np.bool_), (4, 0))
