"""A recorded run's map scored against the world it was driven in (`glassbot eval --recording`).

The map is in the odometry frame of the run, whose origin is the world's start pose (as in the demo
and the simulator). Each cell of the world's evaluation grid takes the class of the map cell under
its centre; the obstacles the planner sees (OBSTACLE, and CANDIDATE when candidates block) are
scored against the ground truth (glass counted as obstacle), over Eq. 2's window. There is no
paper-style baseline for a recording: that needs the same drive with the panes made opaque.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot.evaluation.evaluate import eval_grid, room_window
from glassbot.mapper import metrics
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.sim.world import World


def in_world(
    classes: npt.NDArray[np.int8], grid: GridSpec, world: World, resolution: float
) -> tuple[npt.NDArray[np.int8], GridSpec]:
    """The map resampled onto the world's evaluation grid (UNKNOWN outside the map)."""
    spec = eval_grid(world, resolution)
    cx = spec.origin_x + (np.arange(spec.width) + 0.5) * spec.resolution
    cy = spec.origin_y + (np.arange(spec.height) + 0.5) * spec.resolution
    wx, wy = np.meshgrid(cx, cy)
    # world → map frame: the inverse of the start pose
    s = world.start
    c, sn = math.cos(s.theta), math.sin(s.theta)
    dx, dy = wx - s.x, wy - s.y
    rows, cols = grid.world_to_cells(c * dx + sn * dy, -sn * dx + c * dy)
    inside = (rows >= 0) & (rows < grid.height) & (cols >= 0) & (cols < grid.width)
    out = np.full(spec.shape, CellClass.UNKNOWN, dtype=np.int8)
    out[inside] = classes[rows[inside], cols[inside]]
    return out, spec


def score_in_world(
    classes: npt.NDArray[np.int8], grid: GridSpec, world: World, *, candidates_blocked: bool
) -> dict[str, Any]:
    resampled, spec = in_world(classes, grid, world, grid.resolution)
    win = room_window(world, spec)
    truth = world.rasterize(spec)
    lowest = CellClass.CANDIDATE if candidates_blocked else CellClass.OBSTACLE
    predicted = resampled[win] >= lowest
    occupied, glass = truth.occupied[win], truth.glass[win]
    return {
        "world": world.name,
        "cells": int(predicted.size),
        "obstacle_classes": "OBSTACLE, CANDIDATE" if candidates_blocked else "OBSTACLE",
        "error_rate_truth": metrics.error_rate(predicted, occupied, 0.5),
        "occupied": int(np.count_nonzero(predicted)),
        "observed": int(np.count_nonzero(resampled[win] != CellClass.UNKNOWN)),
        **metrics.score(predicted, occupied, glass).as_dict(),
    }
