"""Descent: each step to the cheapest allowed 8-neighbour; monotone, reaches the goal, no corner cut."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from glassbot.planner import PlanError, descend, wavefront
from tests.planner_reference import bfs_costs, random_grid

STRAIGHT = [(1, 0), (0, 1), (-1, 0), (0, -1)]
DIAGONAL = [(1, 1), (-1, 1), (-1, -1), (1, -1)]


def _allowed(blocked: np.ndarray, cell: tuple[int, int], d: tuple[int, int]) -> bool:
    h, w = blocked.shape
    r, c = cell[0] + d[0], cell[1] + d[1]
    if not (0 <= r < h and 0 <= c < w) or blocked[r, c]:
        return False
    if d[0] and d[1]:  # a diagonal: both cells it passes between must be free
        return not blocked[cell[0] + d[0], cell[1]] and not blocked[cell[0], cell[1] + d[1]]
    return True


@settings(max_examples=300, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    h=st.integers(1, 20),
    w=st.integers(1, 20),
    density=st.floats(0.0, 0.5),
    data=st.data(),
)
def test_descent_is_monotone_reaches_the_goal_and_cuts_no_corner(
    seed: int, h: int, w: int, density: float, data: st.DataObject
) -> None:
    blocked = random_grid(seed, (h, w), density)
    goal = (data.draw(st.integers(0, h - 1)), data.draw(st.integers(0, w - 1)))
    start = (data.draw(st.integers(0, h - 1)), data.draw(st.integers(0, w - 1)))
    blocked[goal] = False
    ref = bfs_costs(blocked, goal)
    assume(ref[start] >= 0)
    path = descend(wavefront(blocked, goal), start, blocked)
    assert path[0] == start
    assert path[-1] == goal
    costs = [int(ref[c]) for c in path]
    assert all(a > b for a, b in itertools.pairwise(costs)), costs
    for a, b in itertools.pairwise(path):
        d = (b[0] - a[0], b[1] - a[1])
        assert d in STRAIGHT + DIAGONAL
        assert _allowed(blocked, a, d), f"step {a} → {b} enters or cuts past a blocked cell"
        # The chosen neighbour is a cheapest allowed one.
        cheapest = min(
            int(ref[a[0] + e[0], a[1] + e[1]]) for e in STRAIGHT + DIAGONAL if _allowed(blocked, a, e)
        )
        assert ref[b] == cheapest


def test_open_field_descent_is_a_straight_line_then_a_diagonal() -> None:
    blocked = np.zeros((10, 12), dtype=np.bool_)
    path = descend(wavefront(blocked, (3, 10)), (0, 0), blocked)
    # Diagonals (cost −2) until the goal's row, then straight (straight beats diagonal on a tie).
    assert path == [(0, 0), (1, 1), (2, 2), (3, 3), *[(3, c) for c in range(4, 11)]]


def test_tie_break_is_up_right_down_left() -> None:
    # (1, 0) and (0, 1) cost the same and the diagonal between them is blocked: "up" (row + 1) wins;
    # from there the diagonal to (2, 1) would cut past (1, 1), so up again.
    blocked = np.zeros((3, 3), dtype=np.bool_)
    blocked[1, 1] = True
    assert descend(wavefront(blocked, (2, 2)), (0, 0), blocked) == [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]
    # Going down-right instead, "right" and "down" tie and "right" comes first.
    assert descend(wavefront(blocked, (0, 2)), (2, 0), blocked) == [(2, 0), (2, 1), (2, 2), (1, 2), (0, 2)]


def test_a_start_without_cost_is_an_error() -> None:
    blocked = np.zeros((3, 5), dtype=np.bool_)
    blocked[:, 2] = True
    costs = wavefront(blocked, (0, 0))
    with pytest.raises(PlanError, match=r"start cell \(1, 4\) has no cost"):
        descend(costs, (1, 4), blocked)
