"""Close-range obstacles: the echoes under D_min that Algorithm 1 drops, kept for the planner."""

from __future__ import annotations

import numpy as np
import pytest

from glassbot.config import MapperConfig
from glassbot.mapper import CellClass, GridSpec, NearRangeObstacles, TransparentMapper
from glassbot.types import Pose2D
from tests.mapper_scans import beam, no_echo, scan, wall_ahead

SPEC = GridSpec(0.15, 64, 64, -4.475, -4.475)
ROBOT = Pose2D(0.0, 0.0, 0.0)
D_MIN = MapperConfig().d_min_m


def test_a_pane_closer_than_dmin_is_an_obstacle_the_papers_mapper_never_sees() -> None:
    pane = scan(wall_ahead(0.35, beam(-0.15), beam(0.15)))  # its specular echo, near normal incidence
    near = NearRangeObstacles(SPEC, D_MIN, min_hits=3)
    paper = TransparentMapper(SPEC, MapperConfig())
    for _ in range(3):
        near.update(pane, ROBOT)
        paper.update(pane, ROBOT, moved=True)
    row, col = SPEC.world_to_cell(0.35, 0.0)
    assert paper.sdc[row, col] == 0 and paper.wdc[row, col] == 0  # Alg. 1 l.2: under D_min
    classes = paper.classify()
    assert classes[row, col] != CellClass.OBSTACLE
    near.mark(classes)
    assert classes[row, col] == CellClass.OBSTACLE
    # Only the cells the echoes fell in: the planner's inflation does the rest.
    assert set(np.unravel_index(near.blocked, SPEC.shape)[1]) == {col}


def test_a_stray_echo_does_not_block_a_cell() -> None:
    ranges = no_echo()
    ranges[beam(0.5)] = 0.3
    near = NearRangeObstacles(SPEC, D_MIN, min_hits=3)
    assert near.update(scan(ranges), ROBOT) == 0
    assert near.update(scan(ranges), ROBOT) == 0
    assert near.blocked.size == 0
    assert near.update(scan(ranges), ROBOT) == 1  # the third echo in the same cell: something is there


@pytest.mark.parametrize("r", [D_MIN, 0.8, 5.0, 0.04, 0.0, float("nan")])
def test_echoes_at_or_beyond_dmin_the_robot_itself_or_none_never_count(r: float) -> None:
    near = NearRangeObstacles(SPEC, D_MIN, min_hits=1)
    near.update(scan(np.full(1081, r, dtype=np.float32)), ROBOT)
    assert near.hits.sum() == 0 and near.blocked.size == 0


def test_the_cell_lies_where_the_sensor_saw_it() -> None:
    near = NearRangeObstacles(SPEC, D_MIN, min_hits=1)
    ranges = no_echo()
    ranges[beam(0.0)] = 0.4
    near.update(scan(ranges), Pose2D(1.0, 2.0, np.pi / 2))  # facing +y: the echo is at (1.0, 2.4)
    assert near.blocked.size == 1
    row, col = np.unravel_index(int(near.blocked[0]), SPEC.shape)
    assert (int(row), int(col)) == SPEC.world_to_cell(1.0, 2.4)


def test_zero_hits_turns_the_layer_off() -> None:
    near = NearRangeObstacles(SPEC, D_MIN, min_hits=0)
    assert near.update(scan(wall_ahead(0.3, beam(-0.3), beam(0.3))), ROBOT) == 0
    classes = np.zeros(SPEC.shape, dtype=np.int8)
    near.mark(classes)
    assert not classes.any()
    with pytest.raises(ValueError, match="min_hits"):
        NearRangeObstacles(SPEC, D_MIN, min_hits=-1)


def test_a_restored_layer_knows_where_and_whence_its_echoes_came_and_an_old_save_does_not() -> None:
    near = NearRangeObstacles(SPEC, D_MIN, min_hits=3)
    for _ in range(3):
        near.update(scan(wall_ahead(0.35, beam(-0.15), beam(0.15))), ROBOT)
    assert near.sub_mask[near.hits > 0].all() and near.dirs[near.hits > 0].all()
    assert not near.sub_mask[near.hits == 0].any() and not near.dirs[near.hits == 0].any()
    back = NearRangeObstacles(SPEC, D_MIN, min_hits=3)
    back.restore(near.layers())
    assert np.array_equal(back.blocked, np.sort(near.blocked))
    assert np.array_equal(back.sub_mask, near.sub_mask) and np.array_equal(back.dirs, near.dirs)
    older = NearRangeObstacles(SPEC, D_MIN, min_hits=3)
    older.restore({"near_hits": near.hits})  # a save from before the layers: each cell keeps its square
    assert older.blocked.size == near.blocked.size and not older.sub_mask.any() and not older.dirs.any()
