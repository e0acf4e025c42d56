"""From which directions a cell's echoes came (glassbot/mapper/directions.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glassbot.mapper.directions import SECTOR_DEG, direction_bit, widest_arc_deg


def seen_from(*degrees: float) -> int:
    mask = 0
    for d in degrees:
        mask |= int(direction_bit(math.cos(math.radians(d)), math.sin(math.radians(d))))
    return mask


def arc(mask: int) -> float:
    return float(widest_arc_deg(np.array([mask], dtype=np.uint64))[0])


def test_a_beam_and_the_opposite_beam_see_the_same_face_of_a_surface() -> None:
    for d in (0.7, 37.0, 91.0, 151.0):
        assert seen_from(d) == seen_from(d + 180.0) == seen_from(d - 180.0)


def test_a_sweep_of_directions_is_one_arc_across_the_ends_of_the_half_circle() -> None:
    assert arc(seen_from(*np.arange(0.0, 40.0, 1.0))) == pytest.approx(40.0, abs=SECTOR_DEG)
    assert arc(seen_from(*np.arange(160.0, 200.0, 1.0))) == pytest.approx(40.0, abs=SECTOR_DEG)
    assert arc((1 << 64) - 1) == 180.0 and arc(0) == 0.0


def test_one_missing_sector_is_bridged_and_two_are_not() -> None:
    one_gap = seen_from(10.0, 13.0, 18.5)  # sectors 3, 4 and 6
    two_gaps = seen_from(10.0, 13.0, 21.0)  # sectors 3, 4 and 7
    assert arc(one_gap) == pytest.approx(4 * SECTOR_DEG)
    assert arc(two_gaps) == pytest.approx(2 * SECTOR_DEG)


def test_two_panes_meeting_at_a_corner_are_two_narrow_arcs_not_one_wide() -> None:
    # Each pane echoes within its lobe around its own normal: 90° apart, 20° each.
    corner = seen_from(*np.arange(-10.0, 10.0, 1.0), *np.arange(80.0, 100.0, 1.0))
    assert arc(corner) < 25.0
