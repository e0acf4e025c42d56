"""The "using only data from LRF" baseline of Table 3."""

from __future__ import annotations

import msgspec
import numpy as np

from glassbot.config import MapperConfig
from glassbot.mapper import CellClass, GridSpec, RawMapper
from glassbot.types import Pose2D
from tests.mapper_scans import BEAMS, beam, no_echo, scan, wall_ahead

SPEC = GridSpec(0.15, 64, 64, -4.475, -4.475)


def test_every_echo_is_a_hit_moving_or_not() -> None:
    m = RawMapper(SPEC, MapperConfig())
    wall = scan(wall_ahead(1.0, beam(-0.5), beam(0.5)))
    m.update(wall, Pose2D(), moved=False)
    m.update(wall, Pose2D(), moved=True)
    assert m.hits.sum() == 2 * (beam(0.5) - beam(-0.5) + 1)
    assert m.hits[SPEC.world_to_cell(1.0, 0.0)] > 2 * MapperConfig().th_non_glass


def test_a_single_echo_is_an_obstacle_by_default_and_the_threshold_is_configurable() -> None:
    r = no_echo()
    r[beam(0.0)] = 2.0
    c = SPEC.world_to_cell(2.0, 0.0)
    plain = RawMapper(SPEC, MapperConfig())
    strict = RawMapper(SPEC, msgspec.structs.replace(MapperConfig(), raw_min_hits=2))
    for m in (plain, strict):
        m.update(scan(r), Pose2D(), moved=True)
    assert plain.classify()[c] == CellClass.OBSTACLE
    assert strict.classify()[c] == CellClass.FREE
    strict.update(scan(r), Pose2D(), moved=True)
    assert strict.classify()[c] == CellClass.OBSTACLE
    classes = plain.classify()
    assert classes[SPEC.world_to_cell(1.0, 0.0)] == CellClass.FREE  # on the beam's way
    assert classes[SPEC.world_to_cell(-1.0, 0.0)] == CellClass.UNKNOWN
    assert not (classes == CellClass.CANDIDATE).any()


def test_out_of_band_ranges_and_off_grid_echoes_are_ignored() -> None:
    m = RawMapper(GridSpec(0.15, 20, 20, -1.5, -1.5), MapperConfig())
    r = np.resize(np.array([0.0, 0.2, 25.0, np.nan, 3.0], dtype=np.float32), BEAMS)
    m.update(scan(r), Pose2D(), moved=True)
    assert not m.hits.any()
    assert m.beams_off_grid == np.count_nonzero(r == 3.0)
    assert m.beams_out_of_range == BEAMS - m.beams_off_grid


def test_classify_writes_into_a_given_array() -> None:
    m = RawMapper(SPEC, MapperConfig())
    out = np.full(SPEC.shape, 9, dtype=np.int8)
    assert m.classify(out) is out
    assert (out == CellClass.UNKNOWN).all()
