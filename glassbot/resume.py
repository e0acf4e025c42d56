"""Starting the daemon on a saved map (`daemon.map`, ``glassbot daemon --map PATH``).

The saved grid is the map frame: the ROS YAML's origin places it, the `.npz` holds the counters
(restored into the mapper, the close-range layer and the matcher's echo statistics) and the robot's
pose when the map was saved. Not all of a mapper's state is saved (the glass-aware mapper's pane
hypotheses, scan counts and RSSI statistics are not), so the saved map's obstacle cells stay
obstacles (`prior`), as its SDC would: the world is static (the paper's assumption 3).

The robot's pose in it at start is, in this order: `daemon.initial_pose`, the saved pose, or a
search of the map's free space; a given pose is searched around as after an outage (the robot may
have been pushed a little), and ``glassbot pose set X Y THETA`` gives one at any time.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from glassbot import log
from glassbot.config import Goal
from glassbot.localization import PoseEstimator
from glassbot.mapper.glass_aware import GlassAwareMapper
from glassbot.mapper.grid import CellClass
from glassbot.mapper.mapset import SavedMap
from glassbot.mapper.near import NearRangeObstacles
from glassbot.mapper.restore import restore_mapper
from glassbot.mapper.transparent import TransparentMapper
from glassbot.types import Pose2D

_log = log.get_logger(__name__)


def pose_of(goal: Goal) -> Pose2D:
    return Pose2D(goal.x, goal.y, math.radians(goal.theta_deg))


def resume(
    saved: SavedMap,
    mapper: GlassAwareMapper | TransparentMapper,
    near: NearRangeObstacles,
    localizer: PoseEstimator,
    classes: npt.NDArray[np.int8],
    *,
    initial: Goal | None,
) -> npt.NDArray[np.int64]:
    """The saved map's layers into fresh mapper, close-range layer and matcher (on `saved.grid`), the
    classes computed from them into `classes`, and the search for the robot's pose begun; returns the
    saved map's obstacle cells (flat indices), to be marked in the classes after every update."""
    missing = restore_mapper(mapper, saved.layers)
    near.restore(saved.layers)
    prior = np.flatnonzero(saved.classes.reshape(-1) == CellClass.OBSTACLE)
    mapper.classify(out=classes)
    mark(classes, prior)
    localizer.restore(saved.layers, mapper, classes)
    near.mark(classes)
    if missing:
        _log.warning("the saved map lacks layers; they start empty", layers=missing)
    # Odometry counts from zero at the first connection: the correction is then the pose itself.
    if initial is not None:
        localizer.set_pose(pose_of(initial), Pose2D(), "the configured initial pose (daemon.initial_pose)")
    elif saved.pose is not None:
        localizer.set_pose(saved.pose, Pose2D(), "the pose saved with the map")
    else:
        localizer.search_globally(classes, "the map names no pose and none is configured")
    return prior


def mark(classes: npt.NDArray[np.int8], cells: npt.NDArray[np.int64]) -> None:
    """OBSTACLE at the flat indices `cells` of a [row, col] class map (in place)."""
    if cells.size:
        classes.reshape(-1)[cells] = CellClass.OBSTACLE
