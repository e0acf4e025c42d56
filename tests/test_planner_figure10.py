"""The paper's Figure 10: the wavefront costs of (a), the descent of (b), the pruning of (c).

Transcription. The paper's text gives Figure 10a as numbers: 11 rows × 13 columns, printed top to
bottom, the goal (cost 0) in row 8, column 2, and row 5 empty in columns 0–8 (a wall, no cost) and
10, 11, 12, 13 in columns 9–12 (the opening). Every cost in the figure is reproduced below exactly;
they are the 4-connected steps to the goal around the wall, which the test checks against our
wavefront. The array rows are the printed rows (orientation does not matter to a cost grid).

Figure 10b marks the robot's start at row 3, column 3 (cost 18) and the slashed path cells
(4,4) (4,5) (4,6) (4,7) (4,8) (5,9) (6,8) (7,7) (8,6) (8,5) (8,4) (8,3) to the goal. That path
steps diagonally from (4,8) to (5,9) and from (5,9) to (6,8), past the end of the wall at (5,8):
the corner cut we forbid by default. With ``allow_corner_cut=True`` our descent gives the paper's
path cell for cell; by default it steps around the wall's end instead (derived by hand below).

Figure 10c keeps (4,4), (4,8), (5,9), (8,6) and the goal: the turning points of (b). The paper does
not say how it prunes; we prune by line of sight (docs/planner.md), which keeps fewer cells: from
the start (3,3) the robot sees (4,9) over the top of the wall, from there (6,9) past its end, and from
(6,9) the goal.
"""

from __future__ import annotations

import numpy as np

from glassbot.planner import descend, prune, wavefront

X = -1  # the wall: no cost

FIGURE_10A = np.array(
    [
        [24, 23, 22, 21, 20, 19, 18, 17, 16, 15, 16, 17, 18],
        [23, 22, 21, 20, 19, 18, 17, 16, 15, 14, 15, 16, 17],
        [22, 21, 20, 19, 18, 17, 16, 15, 14, 13, 14, 15, 16],
        [21, 20, 19, 18, 17, 16, 15, 14, 13, 12, 13, 14, 15],
        [20, 19, 18, 17, 16, 15, 14, 13, 12, 11, 12, 13, 14],
        [X, X, X, X, X, X, X, X, X, 10, 11, 12, 13],
        [4, 3, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12],
        [3, 2, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11],
        [2, 1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10],
        [3, 2, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11],
        [4, 3, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12],
    ],
    dtype=np.int32,
)
WALL = FIGURE_10A == X
GOAL = (8, 2)
START = (3, 3)

FIGURE_10B_PATH = [
    (3, 3), (4, 4), (4, 5), (4, 6), (4, 7), (4, 8), (5, 9),
    (6, 8), (7, 7), (8, 6), (8, 5), (8, 4), (8, 3), (8, 2),
]  # fmt: skip
FIGURE_10C_KEPT = [(4, 4), (4, 8), (5, 9), (8, 6), (8, 2)]


def test_wavefront_gives_the_costs_of_figure_10a() -> None:
    np.testing.assert_array_equal(wavefront(WALL, GOAL), FIGURE_10A)


def test_descent_with_corner_cutting_gives_the_path_of_figure_10b() -> None:
    path = descend(FIGURE_10A, START, WALL, allow_corner_cut=True)
    assert path == FIGURE_10B_PATH
    # Figure 10c's kept cells are exactly where the paper's path turns.
    turns = [
        b
        for a, b, c in zip(path, path[1:], path[2:], strict=False)
        if (b[0] - a[0], b[1] - a[1]) != (c[0] - b[0], c[1] - b[1])
    ]
    assert [*turns, GOAL] == FIGURE_10C_KEPT


def test_default_descent_steps_around_the_end_of_the_wall() -> None:
    path = descend(wavefront(WALL, GOAL), START, WALL)
    # By hand: (4,8) → (5,9) would cut the corner of (5,8), so (4,9) at 11; from (5,9), (6,8) would
    # too, so (6,9) at 9; then the cheapest neighbours as in the figure.
    assert path == [
        (3, 3), (4, 4), (4, 5), (4, 6), (4, 7), (4, 8), (4, 9), (5, 9),
        (6, 9), (7, 8), (8, 7), (8, 6), (8, 5), (8, 4), (8, 3), (8, 2),
    ]  # fmt: skip
    costs = [int(FIGURE_10A[c]) for c in path]
    assert costs == sorted(costs, reverse=True)
    assert len(set(costs)) == len(costs)


def test_line_of_sight_pruning_of_the_figure_10_path() -> None:
    path = descend(wavefront(WALL, GOAL), START, WALL)
    assert prune(path, WALL) == [(3, 3), (4, 9), (6, 9), (8, 2)]
