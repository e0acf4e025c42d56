"""Algorithms 1 and 2 pinned on hand-built scans, one behaviour of the paper per test."""

from __future__ import annotations

import math
from typing import Any

import msgspec
import numpy as np
import pytest

from glassbot.config import MapperConfig
from glassbot.mapper import CellClass, GridSpec, TransparentMapper
from glassbot.types import Pose2D
from tests.mapper_scans import ANGLES, BEAMS, beam, cast, no_echo, room, scan, wall_ahead

# 0.15 m cells; the robot at the origin; x = 1.0, 1.5 and 2.0 m fall in the middle of columns 36, 39, 43
# (0.925-1.075, 1.375-1.525, 1.975-2.125) and y = 0 in row 29 (-0.125-0.025).
SPEC = GridSpec(0.15, 64, 64, -4.475, -4.475)
ROBOT = Pose2D(0.0, 0.0, 0.0)
ROW = 29
COL_1M, COL_1M5, COL_2M = 36, 39, 43


def mapper(**readings: Any) -> TransparentMapper:
    return TransparentMapper(SPEC, msgspec.structs.replace(MapperConfig(), **readings))


def cell_of(x: float, y: float) -> tuple[int, int]:
    row, col = SPEC.world_to_cell(x, y)
    assert SPEC.contains(row, col)
    return row, col


def beams_into_row(x: float, row: int) -> tuple[int, int]:
    """First and last beam whose hit on the plane x = `x` lies in `row`."""
    y = x * np.tan(ANGLES)
    inside = np.nonzero((np.abs(ANGLES) < 1.0) & (np.floor((y - SPEC.origin_y) / SPEC.resolution) == row))[0]
    return int(inside[0]), int(inside[-1])


def test_the_grid_places_the_test_geometry_where_the_tests_expect_it() -> None:
    assert cell_of(0.0, 0.0) == (ROW, 29)
    assert cell_of(1.0, 0.0) == (ROW, COL_1M)
    assert cell_of(1.5, 0.0) == (ROW, COL_1M5)
    assert cell_of(2.0, 0.0) == (ROW, COL_2M)


# --- a wall: Alg. 1 l.6-10 --------------------------------------------------------------------------


@pytest.mark.parametrize("g_exponent", [1, 2])
def test_a_wall_at_1m_gives_long_runs_and_scores_g_of_wdc_only_when_the_robot_moved(g_exponent: int) -> None:
    m = mapper(g_exponent=g_exponent)
    wall = scan(wall_ahead(1.0, beam(-0.6), beam(0.6)))
    m.update(wall, ROBOT, moved=False)
    # Every cell of the wall the beams cover whole holds a run of at least TH_non-glass beams (WDC counts
    # the beams after the first, l.24 then l.7).
    covered = [r for r in range(64) if abs(SPEC.cell_to_world(r, COL_1M)[1]) + 0.075 < math.tan(0.6)]
    assert len(covered) >= 8
    assert all(m.wdc[r, COL_1M] >= MapperConfig().th_non_glass for r in covered)
    assert m.wdc[ROW, COL_1M] == beams_into_row(1.0, ROW)[1] - beams_into_row(1.0, ROW)[0]
    # Standing still, the SDC map does not change (l.8) ...
    assert not m.sdc.any()
    assert m.stats["runs_unmoved"] == m.stats["runs"] > 0
    # ... moving, each closed run adds g(WDC) to its cell (l.9-10).
    m.update(wall, ROBOT, moved=True)
    for r in range(ROW - 3, ROW + 4):
        assert m.sdc[r, COL_1M] == m.wdc[r, COL_1M] ** g_exponent
    before = m.sdc.copy()
    m.update(wall, ROBOT, moved=False)
    assert np.array_equal(m.sdc, before)
    classes = m.classify()
    assert classes[ROW, COL_1M] == CellClass.OBSTACLE
    assert (classes[ROW, 30:COL_1M] == CellClass.FREE).all()  # the beams crossed them
    assert (classes[ROW, COL_1M + 1 :] == CellClass.UNKNOWN).all()  # nothing is known behind the wall


# --- CELL_0: Alg. 1 l.19-23 ------------------------------------------------------------------------


def single_hit(angle: float = 0.0, d: float = 2.0) -> np.ndarray:
    r = no_echo()
    r[beam(angle)] = d
    return r


@pytest.mark.parametrize("persistent", [True, False])
def test_an_isolated_hit_enters_cell0_and_scores_only_when_it_repeats(persistent: bool) -> None:
    m = mapper(cell0_persistent=persistent)
    hit, nothing = scan(single_hit()), scan(no_echo())
    c = cell_of(2.0, 0.0)
    m.update(hit, ROBOT, moved=True)
    assert m.cell0[c] and m.sdc[c] == 0  # WDC 0 < TH_glass, not in CELL_neighbor: appended (l.23)
    assert m.classify()[c] == CellClass.FREE
    # A scan between, so the repeat is not in CELL_neighbor (the t-1 scan saw nothing there).
    m.update(nothing, ROBOT, moved=True)
    m.update(hit, ROBOT, moved=True)
    if persistent:
        # The whole-run reading: the cell repeats "regularly" and scores (l.20-21).
        assert m.sdc[c] == 1 and m.stats["runs_cell0_scored"] == 1
        assert m.classify()[c] == CellClass.CANDIDATE
    else:
        # CELL_0(t) of one scan only: a hit two scans later is a new member again.
        assert m.sdc[c] == 0 and m.stats["runs_cell0_appended"] == 2
    assert m.sdc.sum() == m.sdc[c]


def test_a_hit_that_does_not_repeat_never_scores() -> None:
    m = mapper()
    m.update(scan(single_hit(0.0)), ROBOT, moved=True)
    for k in range(5):
        m.update(scan(single_hit(0.3 + 0.1 * k)), ROBOT, moved=True)
    assert not m.sdc.any()
    assert m.stats["runs_cell0_appended"] == 6


def test_an_isolated_hit_while_standing_is_not_even_remembered() -> None:
    m = mapper()
    for _ in range(3):
        m.update(scan(single_hit()), ROBOT, moved=False)
    assert not m.cell0.any() and not m.sdc.any()


# --- CELL_neighbor: Alg. 1 l.11 ----------------------------------------------------------------------


def test_a_hit_repeated_by_the_same_beam_in_the_next_scan_is_a_candidate() -> None:
    """Condition 2: reflection noise recurs continuously; cell_{n-1}(t) ∈ CELL_neighbor(cell_{n-1}(t-1))."""
    m = mapper()
    hit = scan(single_hit())
    m.update(hit, ROBOT, moved=True)
    m.update(hit, ROBOT, moved=True)
    # Nothing with SDC > 0 lies on the line to it, so the end cell itself gets +1 (l.17-18).
    assert m.sdc[cell_of(2.0, 0.0)] == 1
    assert m.stats["runs_candidate"] == 1 and m.stats["runs_candidate_endpoint"] == 1


@pytest.mark.parametrize(("shift", "candidate"), [(1, True), (-1, True), (2, False), (-2, False)])
def test_cell_neighbor_spans_r_beams_either_side(shift: int, candidate: bool) -> None:
    m = mapper()
    a = 0.0
    d = 2.0
    first, second = no_echo(), no_echo()
    first[beam(a) + shift] = d  # same cell (2 mm apart at 2 m), beam index `shift` away
    second[beam(a)] = d
    m.update(scan(first), ROBOT, moved=True)
    m.update(scan(second), ROBOT, moved=True)
    assert (m.stats["runs_candidate"] == 1) is candidate


def test_cell_neighbor_by_cells_accepts_the_adjacent_cell() -> None:
    first, second = single_hit(d=2.05), single_hit(d=2.20)  # columns 43 and 44, same beam
    assert cell_of(2.05, 0.0)[1] + 1 == cell_of(2.20, 0.0)[1]
    for mode, candidate in (("beams", False), ("cells", True)):
        m = mapper(neighbor_mode=mode)
        m.update(scan(first), ROBOT, moved=True)
        m.update(scan(second), ROBOT, moved=True)
        assert (m.stats["runs_candidate"] == 1) is candidate, mode


# --- Algorithm 2: a phantom behind known glass ---------------------------------------------------


def dense(x: float) -> np.ndarray:
    lo, hi = beams_into_row(x, ROW)
    return wall_ahead(x, lo, hi)


def short_run(x: float, beams: int) -> np.ndarray:
    lo, hi = beams_into_row(x, ROW)
    mid = (lo + hi) // 2
    return wall_ahead(x, mid, mid + beams - 1)


def glass_and_behind(m: TransparentMapper) -> tuple[int, int, int]:
    """Give the glass cell (1 m), a cell behind it (1.5 m) and the phantom's cell (2 m) SDC > 0."""
    for x in (1.0, 1.5, 2.0):
        m.update(scan(dense(x)), ROBOT, moved=True)
    g, mid, ph = (int(m.sdc[ROW, c]) for c in (COL_1M, COL_1M5, COL_2M))
    assert g > 3 and mid > 3 and ph > 3
    return g, mid, ph


@pytest.mark.parametrize(("beams", "amount"), [(4, 3), (2, 1)])
def test_a_phantom_behind_known_glass_reinforces_the_glass_and_lowers_the_cells_behind(
    beams: int, amount: int
) -> None:
    m = mapper()
    g, mid, ph = glass_and_behind(m)
    # A short run (WDC = beams - 1 >= TH_glass) ends at 2 m, behind the glass cell on the same line.
    m.update(scan(short_run(2.0, beams)), ROBOT, moved=True)
    # WDC 3 >= TH_glass-surface: the amount is g(3) = 3 (Alg. 2 l.2-3, l.9-10); WDC 1: 1 (l.5, l.12).
    assert m.stats["runs_candidate_reinforced"] == 1
    assert m.sdc[ROW, COL_1M] == g + amount
    assert m.sdc[ROW, COL_1M5] == mid - amount
    assert m.sdc[ROW, COL_2M] == ph - amount  # the end cell is lowered, not scored
    # Between them nothing had evidence, and a count does not go below zero.
    assert not m.sdc[ROW, COL_1M + 1 : COL_1M5].any() and not m.sdc[ROW, COL_1M5 + 1 : COL_2M].any()
    # In front of the glass nothing changes.
    assert not m.sdc[ROW, :COL_1M].any()


def test_without_the_clamp_the_cells_behind_the_glass_go_negative() -> None:
    m = mapper(sdc_clamp_zero=False)
    glass_and_behind(m)
    m.update(scan(short_run(2.0, 4)), ROBOT, moved=True)
    assert (m.sdc[ROW, COL_1M + 1 : COL_1M5] == -3).all()


def test_the_literal_assignment_reading_sets_the_cells_behind() -> None:
    m = mapper(alg2_behind_op="assign")
    g, _, _ = glass_and_behind(m)
    m.update(scan(short_run(2.0, 4)), ROBOT, moved=True)
    assert m.sdc[ROW, COL_1M] == g + 3
    assert (m.sdc[ROW, COL_1M + 1 : COL_2M + 1] == 3).all()


def test_every_positive_cell_along_the_line_when_the_search_does_not_stop() -> None:
    m = mapper(alg2_first_only=False)
    g, mid, ph = glass_and_behind(m)
    m.update(scan(short_run(2.0, 4)), ROBOT, moved=True)
    # The glass is reinforced and lowers what is behind; the 1.5 m cell is still positive, so it is
    # reinforced in turn (+3 -3) and lowers the phantom a second time.
    assert m.sdc[ROW, COL_1M] == g + 3
    assert m.sdc[ROW, COL_1M5] == mid
    assert m.sdc[ROW, COL_2M] == ph - 6
    assert m.stats["runs_candidate_reinforced"] == 1


@pytest.mark.parametrize(("includes_end", "expected_gain"), [(False, 1), (True, 3)])
def test_whether_the_end_cell_takes_part_in_the_search(includes_end: bool, expected_gain: int) -> None:
    m = mapper(search_includes_end=includes_end)
    m.update(scan(dense(2.0)), ROBOT, moved=True)
    before = int(m.sdc[ROW, COL_2M])
    m.update(scan(short_run(2.0, 4)), ROBOT, moved=True)
    # Nothing positive in front of it: l.18 gives +1, unless the end cell is itself cell_L1 (+g(3)).
    assert m.sdc[ROW, COL_2M] == before + expected_gain


# --- what never touches a cell ---------------------------------------------------------------------


def test_ranges_below_dmin_above_dmax_zero_or_nan_never_touch_a_cell() -> None:
    m = mapper()
    bad = np.array([0.0, 0.3, 0.4999, 20.01, 35.0, np.nan, np.inf, -1.0], dtype=np.float32)
    r = np.resize(bad, BEAMS)
    for _ in range(3):
        m.update(scan(r), ROBOT, moved=True)
    assert not m.wdc.any() and not m.sdc.any() and not m.seen.any() and not m.cell0.any()
    assert m.stats["beams_out_of_range"] == 3 * BEAMS and m.stats["runs"] == 0
    assert (m.classify() == CellClass.UNKNOWN).all()


def test_the_range_limits_themselves_count() -> None:
    big = GridSpec(0.15, 300, 300, -22.5, -22.5)
    m = TransparentMapper(big, MapperConfig())
    r = no_echo()
    r[beam(0.0)] = 0.5  # D_min <= d <= D_max (l.2)
    r[beam(1.0)] = 20.0
    m.update(scan(r), ROBOT, moved=True)
    assert m.stats["beams_out_of_range"] == BEAMS - 2
    assert m.cell0[big.world_to_cell(0.5, 0.0)]
    assert m.cell0[big.world_to_cell(20.0 * math.cos(1.0), 20.0 * math.sin(1.0))]


def test_beams_ending_outside_the_grid_are_counted_and_ignored() -> None:
    small = GridSpec(0.15, 20, 20, -1.5, -1.5)  # ±1.5 m
    m = TransparentMapper(small, MapperConfig())
    wall = scan(wall_ahead(2.0, beam(-0.3), beam(0.3)))
    m.update(wall, ROBOT, moved=True)
    m.update(wall, ROBOT, moved=True)
    assert m.stats["beams_off_grid"] == 2 * (beam(0.3) - beam(-0.3) + 1)
    assert not m.sdc.any() and not m.wdc.any() and not m.seen.any()


def test_a_laser_outside_the_grid_skips_the_scan() -> None:
    m = mapper()
    m.update(scan(dense(1.0)), Pose2D(30.0, 0.0, 0.0), moved=True)
    assert m.stats["scans_sensor_off_grid"] == 1 and not m.sdc.any()


# --- the end of a scan -------------------------------------------------------------------------------


@pytest.mark.parametrize("flush", [True, False])
def test_the_run_of_the_last_beam_is_flushed(flush: bool) -> None:
    m = mapper(flush_last_run=flush)
    # The last beams (135°, behind on the left) see a wall; the run reaches beam 1081.
    r = no_echo()
    a = ANGLES[BEAMS - 20 :]
    r[BEAMS - 20 :] = -1.0 / np.cos(a)  # the plane x = -1
    m.update(scan(r), ROBOT, moved=True)
    c = cell_of(-1.0, -1.0 * math.tan(ANGLES[-1]))
    assert m.wdc[c] >= MapperConfig().th_non_glass
    if flush:
        assert m.sdc[c] == m.wdc[c]
    else:
        assert m.sdc[c] == 0  # the run before it closed; this one never did


# --- the readings of line 24 -------------------------------------------------------------------------


def two_runs_in_one_cell() -> np.ndarray:
    """Beams n, n+1 in cell X, n+2 in another cell, n+3, n+4 in X again."""
    r = no_echo()
    i = beam(-0.02)
    r[i : i + 5] = [2.0, 2.0, 3.0, 2.0, 2.0]
    return r


@pytest.mark.parametrize(("reset", "expected"), [("run", 2), ("scan", 3)])
def test_line_24_where_wdc_restarts(reset: str, expected: int) -> None:
    m = mapper(wdc_reset=reset, th_glass=1, th_non_glass=2)
    m.update(scan(two_runs_in_one_cell()), ROBOT, moved=True)
    # "run": two runs of WDC 1, each a candidate with nothing in front: +1 +1. "scan": WDC goes on
    # counting across the interruption, the second run has WDC 2 >= TH_non-glass: +1 +g(2).
    assert m.sdc[cell_of(2.0, -0.03)] == expected


# --- a room with glass, end to end -------------------------------------------------------------------


def test_driving_past_glass_the_algorithm_marks_fewer_phantoms_than_echoes() -> None:
    """Not a score (the eval measures): the map is sane — walls become obstacles, the room's inside
    stays free, and the algorithm keeps fewer cells behind the glass than there were echoes there."""
    from glassbot.mapper import RawMapper

    segs = room()
    spec = GridSpec(0.15, 34, 32, -0.6, -0.6)
    cfg = MapperConfig()
    alg, raw = TransparentMapper(spec, cfg), RawMapper(spec, cfg)
    rng = np.random.default_rng(1)
    for k in range(120):
        pose = Pose2D(0.5 + 0.025 * k, 1.7, 0.0)
        s = scan(cast(pose, segs, rng))
        alg.update(s, pose, moved=True)
        raw.update(s, pose, moved=True)
    a, r = alg.classify(), raw.classify()
    south = spec.world_to_cell(2.0, 0.0)
    assert a[south] == CellClass.OBSTACLE and r[south] == CellClass.OBSTACLE
    inside = spec.world_to_cell(2.0, 1.0)
    assert a[inside] == CellClass.FREE
    behind = np.zeros(spec.shape, dtype=bool)
    r0, _ = spec.world_to_cell(0.0, 2.2)
    r1, _ = spec.world_to_cell(0.0, 3.3)
    behind[r0 : r1 + 1, 3:28] = True
    assert np.count_nonzero(a[behind] >= CellClass.CANDIDATE) < np.count_nonzero(
        r[behind] == CellClass.OBSTACLE
    )


# --- the readings in the config file -----------------------------------------------------------------


def test_the_readings_are_set_from_the_config_file_and_checked(tmp_path: Any) -> None:
    from glassbot import config

    path = tmp_path / "glassbot.yaml"
    path.write_text("mapper:\n  wdc_reset: scan\n  raster: bresenham\n  sdc_obstacle_min: 8\n")
    m = config.load(path).mapper
    assert (m.wdc_reset, m.raster, m.sdc_obstacle_min, m.cell0_persistent) == ("scan", "bresenham", 8, True)
    path.write_text("mapper:\n  alg2_behind_op: add\n")
    with pytest.raises(config.ConfigError, match=r"\$\.mapper\.alg2_behind_op: invalid enum value 'add'"):
        config.load(path)
    path.write_text("mapper:\n  sdc_candidate_min: 9\n")
    with pytest.raises(config.ConfigError, match="sdc_candidate_min must not exceed sdc_obstacle_min"):
        config.load(path)
