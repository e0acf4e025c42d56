"""Equation 2 and the safety measures, on arrays small enough to check by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glassbot.mapper import CellClass
from glassbot.mapper.metrics import (
    cohen_kappa,
    confusion,
    error_rate,
    glass_recall,
    phantom_mask,
    phantoms,
    score,
)

# A 3 x 4 result ("rate of how long the cell had been occupied") and its binary baseline.
RESULT = np.array(
    [
        [0.9, 0.8, 0.1, 0.0],
        [0.5, 0.0, 0.7, 0.2],
        [0.0, 0.6, 0.0, 0.0],
    ]
)
BASE = np.array(
    [
        [1, 1, 1, 0],
        [0, 0, 1, 0],
        [0, 0, 0, 0],
    ]
)


def test_equation_2_by_hand() -> None:
    # > 0.5: [[1 1 0 0] [0 0 1 0] [0 1 0 0]]; differs from BASE at (0,2) and (2,1): 2 of 12 cells.
    assert error_rate(RESULT, BASE, 0.5) == pytest.approx(100 * 2 / 12)
    # 0.5 itself is not above the threshold; at 0.4 it is, and (1,0) differs too.
    assert error_rate(RESULT, BASE, 0.4) == pytest.approx(100 * 3 / 12)
    # Above 0.05: (0,0) (0,1) (0,2) (1,0) (1,2) (1,3) (2,1) -> differs at (1,0) (1,3) (2,1).
    assert error_rate(RESULT, BASE, 0.05) == pytest.approx(100 * 3 / 12)
    assert error_rate(BASE, BASE, 0.5) == 0.0


def test_equation_2_on_a_class_layer_counts_candidates_or_not_by_the_threshold() -> None:
    classes = np.array([[CellClass.OBSTACLE, CellClass.CANDIDATE], [CellClass.FREE, CellClass.UNKNOWN]])
    truth = np.array([[True, True], [False, False]])
    assert error_rate(classes, truth, CellClass.CANDIDATE) == 25.0  # obstacles only
    assert error_rate(classes, truth, CellClass.FREE) == 0.0  # candidates count as obstacles


def test_the_baseline_must_be_binary_and_the_shapes_equal() -> None:
    with pytest.raises(ValueError, match="binary"):
        error_rate(RESULT, RESULT, 0.5)
    with pytest.raises(ValueError, match="shape"):
        error_rate(RESULT, BASE[:2], 0.5)


def test_precision_recall_f1_and_kappa_by_hand() -> None:
    pred = RESULT > 0.5
    truth = BASE.astype(bool)
    c = confusion(pred, truth)
    assert (c.tp, c.fp, c.fn, c.tn) == (3, 1, 1, 7)
    assert c.precision == pytest.approx(3 / 4) and c.recall == pytest.approx(3 / 4)
    assert c.f1 == pytest.approx(3 / 4)
    # p_o = 10/12; p_e = (4*4 + 8*8) / 144 = 80/144; kappa = (p_o - p_e) / (1 - p_e) = 0.625.
    assert cohen_kappa(pred, truth) == pytest.approx((10 / 12 - 80 / 144) / (1 - 80 / 144))
    assert cohen_kappa(truth, truth) == 1.0


def test_undefined_ratios_are_nan() -> None:
    empty = np.zeros((2, 2), dtype=bool)
    c = confusion(empty, empty)
    assert math.isnan(c.precision) and math.isnan(c.recall) and math.isnan(c.f1) and math.isnan(c.kappa)
    assert math.isnan(glass_recall(empty, empty))


def test_glass_recall_is_the_share_of_glass_cells_marked_obstacle() -> None:
    glass = np.zeros((3, 5), dtype=bool)
    glass[1, 1:4] = True
    pred = np.zeros_like(glass)
    pred[1, 1] = pred[1, 3] = True
    pred[0, 0] = True  # elsewhere: does not count
    assert glass_recall(pred, glass) == pytest.approx(2 / 3)


def test_a_phantom_is_an_obstacle_farther_than_one_cell_from_any_real_surface() -> None:
    truth = np.zeros((7, 7), dtype=bool)
    truth[3, :] = True  # a pane along row 3
    pred = np.zeros_like(truth)
    pred[3, 2] = True  # on it
    pred[4, 5] = True  # one cell off: a thick drawing, not a phantom
    pred[5, 1] = True  # two cells behind: a ghost
    pred[6, 6] = True
    assert phantoms(pred, truth) == 2
    assert np.argwhere(phantom_mask(pred, truth)).tolist() == [[5, 1], [6, 6]]
    assert phantoms(pred, truth, margin=0) == 3
    assert phantoms(pred, truth, margin=2) == 1


def test_score_bundles_every_measure() -> None:
    truth = BASE.astype(bool)
    pred = RESULT > 0.5
    glass = np.zeros_like(truth)
    glass[0, 2] = glass[1, 2] = True
    s = score(pred, truth, glass).as_dict()
    assert s["glass_recall"] == 0.5 and s["phantoms"] == 0 and s["f1"] == pytest.approx(0.75)
