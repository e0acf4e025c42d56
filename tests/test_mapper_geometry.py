"""Equation 1 with the mount, and the rasterisation of Figure 9."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from glassbot.config import MapperConfig, Mount
from glassbot.mapper import GridSpec, RawMapper, grid_around, sensor_pose
from glassbot.mapper.geometry import bresenham, line_buffer, mark_passed, supercover
from glassbot.types import Pose2D
from tests.mapper_scans import beam, no_echo, scan

W = H = 40


def line(fn, r0: int, c0: int, r1: int, c1: int) -> list[tuple[int, int]]:  # type: ignore[no-untyped-def]
    out = np.empty(W + H + 1, dtype=np.int64)
    k = fn(r0, c0, r1, c1, W, H, out)
    return [(int(v) // W, int(v) % W) for v in out[:k]]


def test_the_sensor_sits_at_its_mount_on_the_turned_robot() -> None:
    p = sensor_pose(Pose2D(1.0, 2.0, math.pi / 2), Mount(x=0.021, y=0.0, theta=0.0))
    assert math.isclose(p.x, 1.0, abs_tol=1e-12) and math.isclose(p.y, 2.021)
    assert math.isclose(p.theta, math.pi / 2)


def test_equation_1_puts_an_echo_where_the_beam_ended() -> None:
    spec = GridSpec(0.15, 60, 60, -4.5, -4.5)
    raw = RawMapper(spec, MapperConfig())
    robot = Pose2D(0.3, -0.2, math.radians(90.0))
    mount = Mount(x=0.3, y=0.1, theta=math.radians(-90.0))  # a laser turned to look right of the robot
    s = sensor_pose(robot, mount)
    r = no_echo()
    r[beam(math.radians(45.0))] = 2.0  # 45° left of the laser's axis
    raw.update(scan(r), s, moved=False)
    # Laser at (0.3 - 0.1, -0.2 + 0.3) = (0.2, 0.1), looking along +x (90° - 90°); the beam at +45°.
    x = 0.2 + 2.0 * math.cos(math.radians(45.0))
    y = 0.1 + 2.0 * math.sin(math.radians(45.0))
    assert np.argwhere(raw.hits).tolist() == [list(spec.world_to_cell(x, y))]


def test_the_default_grid_is_50m_square_around_the_start() -> None:
    spec = grid_around(MapperConfig(), 10.0, -3.0)
    assert spec.shape == (334, 334) and spec.resolution == 0.15
    assert spec.world_to_cell(10.0, -3.0) == (167, 167)


def four_connected(cells: list[tuple[int, int]]) -> bool:
    return all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in itertools.pairwise(cells))


def eight_connected(cells: list[tuple[int, int]]) -> bool:
    return all(max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1 for a, b in itertools.pairwise(cells))


coord = st.integers(min_value=0, max_value=W - 1)


@settings(max_examples=200, deadline=None)
@given(coord, coord, coord, coord)
def test_supercover_walks_every_crossed_cell_from_cell_r_to_the_end(
    r0: int, c0: int, r1: int, c1: int
) -> None:
    cells = line(supercover, r0, c0, r1, c1)
    assert cells[0] == (r0, c0) and cells[-1] == (r1, c1)
    assert len(cells) == abs(r1 - r0) + abs(c1 - c0) + 1 == len(set(cells))
    assert four_connected(cells)
    # The segment between the centres passes through every cell listed: the cell's centre is no farther
    # from the line than half the cell's width across the line's direction.
    dr, dc = r1 - r0, c1 - c0
    n = math.hypot(dr, dc)
    if n:
        for r, c in cells:
            assert abs((r - r0) * dc - (c - c0) * dr) / n <= (abs(dr) + abs(dc)) / (2 * n) + 1e-9


@settings(max_examples=200, deadline=None)
@given(coord, coord, coord, coord)
def test_bresenham_is_the_8_connected_line(r0: int, c0: int, r1: int, c1: int) -> None:
    cells = line(bresenham, r0, c0, r1, c1)
    assert cells[0] == (r0, c0) and cells[-1] == (r1, c1)
    assert len(cells) == max(abs(r1 - r0), abs(c1 - c0)) + 1
    assert eight_connected(cells)


def test_a_ray_cannot_slip_through_a_diagonal_pane_with_supercover() -> None:
    """Why supercover: a pane rasterised diagonally has cells touching only at corners."""
    pane = {(k, 10 - k) for k in range(11)}
    assert not pane & set(line(bresenham, 0, 1, 10, 11))  # Bresenham steps between two pane cells
    assert pane & set(line(supercover, 0, 1, 10, 11))


def test_a_cell_centre_lies_in_its_cell_and_half_a_cell_from_its_corner() -> None:
    spec = GridSpec(0.15, 7, 5, -1.2, 0.3)
    rows, cols = np.indices(spec.shape)
    xs, ys = spec.cell_centres(rows, cols)
    back_rows, back_cols = spec.world_to_cells(xs, ys)
    assert np.array_equal(back_rows, rows) and np.array_equal(back_cols, cols)
    assert spec.cell_to_world(0, 0) == (xs[0, 0], ys[0, 0])
    assert math.isclose(xs[0, 0], -1.2 + 0.075) and math.isclose(ys[4, 6], 0.3 + 4.5 * 0.15)


def test_a_scan_passes_the_cells_before_each_echo_once_and_past_the_grids_edge_too() -> None:
    spec = GridSpec(0.1, W, H, 0.0, 0.0)
    last_scan = np.full(W * H, -1, dtype=np.int32)
    passed = np.zeros(W * H, dtype=np.int32)
    beam = line_buffer(spec, 10.0)

    def one_scan(scan: int, angles: list[float], r: float) -> None:
        a = np.array(angles)
        mark_passed(0.05, 2.05, np.cos(a), np.sin(a), np.full(a.shape, r), spec.origin_x, spec.origin_y,
                    spec.resolution, W, H, 1, scan, beam, last_scan, passed)  # fmt: skip

    one_scan(0, [0.0, 0.0, 0.001], 2.0)  # three beams east along row 20 to the cell (20, 20)
    row = passed.reshape(H, W)[20]
    assert list(row[:21]) == [1] * 19 + [0, 0]  # once a scan; not the echo's cell nor the one before
    one_scan(1, [0.0], 9.0)  # an echo 5 m beyond the grid's east edge: every cell of the row inside
    assert list(row[:21]) == [2] * 19 + [1, 1] and row[39] == 1
    assert passed.sum() == 19 + 40  # nothing off the line
