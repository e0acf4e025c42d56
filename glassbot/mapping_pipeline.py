"""Scan + odometry → map: the part of a daemon step that `glassbot replay` runs again offline.

One implementation, so that a recording replayed with the same config builds the same map: the
odometry is chained into the map frame across base reconnects and kept in a pose buffer; each scan
gets the robot's pose at its stamp and the laser's pose through the mount (Eq. 1), the motion gate
(Alg. 1 line 8), the mapper's update, the close-range layer, and the cell classes the planner and
the safety read.

The pose of a scan is odometry corrected by matching the scan against the map
(glassbot/localization/): the map is built from the corrected poses.

Frames: the map frame is the odometry frame of the first base connection (the robot starts at
(0, 0, 0)), or a saved map's (`daemon.map`). A new connection counts odometry from zero again and is
chained onto the last pose the old one reported; the robot may have rolled on unseen meanwhile, so
the next scans are searched for wider against the map, and mapped only once one matches.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot import log
from glassbot.config import Config, Goal, Mount
from glassbot.localization import PoseEstimator
from glassbot.mapper.directions import widest_arc_deg
from glassbot.mapper.factory import make_mapper
from glassbot.mapper.geometry import sensor_pose
from glassbot.mapper.glass_aware import GlassAwareMapper
from glassbot.mapper.grid import GridSpec
from glassbot.mapper.mapset import SavedMap
from glassbot.mapper.motion import MotionGate
from glassbot.mapper.near import NearRangeObstacles
from glassbot.planner.surfaces import CellSurfaces
from glassbot.planner.surfaces import build as build_surfaces
from glassbot.pose_buffer import PoseBuffer
from glassbot.resume import mark, resume
from glassbot.types import LaserScan, Odometry, Pose2D

_log = log.get_logger(__name__)

# Scans this far apart mean the laser was away (it reconnects after its link drops): the next scan is
# searched for wider against the map, as after a base reconnect. Read from the scans' stamps, so that
# a replay does the same.
SCAN_GAP_S = 1.0
# No pane stands where the robot's body is, within its inscribed radius less what the pose may be
# off by (the matcher's, a few centimetres: bench/bench_missions.py).
BODY_POSE_MARGIN_M = 0.05


def close_range_layer(cfg: Config, grid: GridSpec) -> NearRangeObstacles:
    """The daemon's close-range obstacles on `grid`: what the laser sees under D_min, which the paper's
    mapper drops, and what the safety box sees while the robot stands (when the paper's mapper maps
    nothing). The planner must know both."""
    reach = max(cfg.mapper.d_min_m, cfg.robot.front_m + cfg.safety.stopping_distance_m)
    return NearRangeObstacles(grid, reach, cfg.safety.near_range_hits)


class OdometryFrames:
    """Odometry poses of successive base sessions → one map frame."""

    def __init__(self) -> None:
        self._session: object = None
        self.offset = Pose2D()  # map frame ← the current session's odometry frame
        self.last: Pose2D | None = None  # the last pose, map frame
        self.reconnects = 0  # sessions chained onto an earlier one

    def to_map(self, session: object, pose: Pose2D) -> Pose2D:
        """`pose` of `session` (any token that changes with each connection) in the map frame."""
        if session != self._session:
            self._session = session
            if self.last is not None:
                self.offset = self.last.compose(pose.inverse())
                self.reconnects += 1
                _log.info("odometry continues across the reconnect", at=str(self.last))
        self.last = self.offset.compose(pose)
        return self.last


@dataclass(frozen=True, slots=True)
class MapStep:
    """What one scan did to the map."""

    scan: LaserScan
    robot: Pose2D  # at the scan's stamp, map frame: odometry corrected by the matcher
    sensor: Pose2D  # robot ⊕ lidar mount
    moved: bool  # Alg. 1 line 8, as the motion gate decided
    # False while the pose is searched for after an outage: nothing was mapped, the robot must wait.
    trusted: bool = True


class MapPipeline:
    def __init__(self, cfg: Config, grid: GridSpec | None = None) -> None:
        mc, dc = cfg.mapper, cfg.daemon
        self.grid = grid or GridSpec.around(0.0, 0.0, mc.width_m, mc.height_m, mc.resolution_m)
        self._mount = cfg.lidar.mount
        self._body_m = max(0.0, cfg.robot.inscribed_radius_m - BODY_POSE_MARGIN_M)
        self._diffuse_arc_deg = cfg.planner.diffuse_arc_deg
        self.mapper = make_mapper(self.grid, mc)
        self.near = close_range_layer(cfg, self.grid)
        self.classes = self.mapper.classify()  # updated in place by every step
        self.motion = MotionGate(dc.motion_threshold_m, dc.motion_threshold_rad, mc.moved_counts_rotation)
        self.poses = PoseBuffer()  # odometry, chained across sessions (the odometry frame)
        self.frames = OdometryFrames()
        self.localizer = PoseEstimator(self.grid, cfg.localization, self._mount, mc.d_min_m, mc.d_max_m)
        self.scans = 0  # scans mapped
        self._prior = np.zeros(0, dtype=np.int64)  # a saved map's obstacle cells (resume)
        self._last_stamp: float | None = None  # of the last scan placed

    @property
    def mount(self) -> Mount:
        return self._mount

    @mount.setter
    def mount(self, mount: Mount) -> None:  # the replay of a ROS bag learns it from /tf_static
        self._mount = mount
        self.localizer.set_mount(mount)

    def add_odometry(self, session: object, odo: Odometry) -> Pose2D:
        """One odometry reading of a base session; returns it chained across the sessions (the map
        frame before the matcher's correction: the robot is `localizer.correction ∘` it)."""
        reconnects = self.frames.reconnects
        pose = self.frames.to_map(session, odo.pose)
        if self.frames.reconnects != reconnects:  # it may have rolled on its last setpoint meanwhile
            self.localizer.relocalize("the base reconnected")
        self.poses.add(odo.stamp, pose)
        return pose

    def pose(self) -> Pose2D | None:
        """The robot's latest pose in the map frame: the latest odometry, corrected."""
        latest = self.poses.latest()
        return None if latest is None else self.localizer.correction.compose(latest[1])

    def update(self, scan: LaserScan) -> MapStep | None:
        """Map one scan; None (and nothing mapped) when the odometry cannot place it."""
        odom = self.poses.pose_at(scan.stamp)
        if odom is None:
            return None
        if self._last_stamp is not None and scan.stamp - self._last_stamp > SCAN_GAP_S:
            # The laser was away (a reconnect): what the robot did meanwhile only odometry saw.
            self.localizer.relocalize(f"no scan for {scan.stamp - self._last_stamp:.1f} s")
        self._last_stamp = scan.stamp
        located = self.localizer.locate(scan, odom)
        robot = located.pose
        sensor = sensor_pose(robot, self.mount)
        if not located.trusted:
            return MapStep(scan, robot, sensor, False, trusted=False)
        moved = self.motion(odom)  # motion is what the wheels say, not the matcher's jitter
        # WDC/SDC update (Algorithms 1-2), then the classes, with the close-range obstacles the
        # paper's mapper cannot see.
        self.mapper.update(scan, sensor, moved)
        if isinstance(self.mapper, GlassAwareMapper):
            self.mapper.clear_body(robot.x, robot.y, self._body_m)
        if self.near.update(scan, sensor):
            _log.debug("close-range obstacle", cells=int(self.near.blocked.size))
        self.mapper.classify(out=self.classes)
        mark(self.classes, self._prior)
        self.localizer.update_map(scan, sensor, self.mapper, self.classes)
        self.near.mark(self.classes)
        self.scans += 1
        return MapStep(scan, robot, sensor, moved)

    def surfaces(
        self, blocked: npt.NDArray[np.bool_], margin_m: float, *, every_echo: bool = False
    ) -> CellSurfaces | None:
        """Where in their cells the obstacles of `blocked` (H, W) lie, for the planner and the safety
        box (glassbot/planner/surfaces.py): the sub-squares their direct echoes fell in, a found
        pane's piece. None with the paper's mapper (no echoes of its own): every obstacle fills its
        square. `every_echo`: every cell's echoes, a pane's and close ones too (what a turn on the
        spot keeps clear of: turning.py; glass going on unseen past its echoes is the planner's
        care, which keeps the path clear of the whole square)."""
        m = self.mapper
        if not isinstance(m, GlassAwareMapper):
            return None
        # Only where the echoes came from a diffuse surface: a specular one (glass near normal
        # incidence) may go on unseen beyond where it echoed, and keeps its square. So does a cell
        # seen under D_min, whose close echoes' RSSI is not kept and where a pane seen near normal from
        # afar can pass as diffuse (docs/glass.md: its sub-squares let a path cut a frameless corner),
        # unless its echoes came from directions wider than a pane's lobe: a door's jamb, seen from
        # wherever the robot passed it (mapper/directions.py), with its close echoes' sub-squares.
        near = self.near.blocked
        masks = m.surface_mask().reshape(-1)
        masks[near] |= self.near.sub_mask.reshape(-1)[near]
        dirs = m.hit_dirs.reshape(-1)[near] | self.near.dirs.reshape(-1)[near]
        if not every_echo:
            narrow = near[widest_arc_deg(dirs) < self._diffuse_arc_deg]
            masks[narrow] = 0
            masks[m.specular().reshape(-1)] = 0
        panes = np.flatnonzero(blocked.reshape(-1) & m.pane_cells.reshape(-1))
        return build_surfaces(
            self.grid, masks, panes, panes=m.panes(), margin_m=margin_m, continuations=m.continuations()
        )

    def continuations(self) -> npt.NDArray[np.bool_] | None:
        """(H, W): where a found glass screen may go on unseen past a door in it, which the planner
        prices (`GlassAwareMapper.continuations`); None with the paper's mapper."""
        m = self.mapper
        return m.continuations() if isinstance(m, GlassAwareMapper) else None

    def revisable(self) -> npt.NDArray[np.bool_]:
        """The cells the mapper may still take back without a new echo: panes inferred from mirror
        images alone (the glass-aware mapper withdraws a pane that later views refute)."""
        if isinstance(self.mapper, GlassAwareMapper):
            return self.mapper.inferred_panes
        return np.zeros(self.grid.shape, dtype=np.bool_)

    def snapshot(self) -> tuple[npt.NDArray[np.int8], dict[str, npt.NDArray[Any]]]:
        """Copies of the classes and of every layer worth saving (the map files' content)."""
        layers = {name: np.array(layer, copy=True) for name, layer in self.mapper.layers().items()}
        layers.update(self.near.layers())
        layers.update(self.localizer.layers())
        return self.classes.copy(), layers

    def resume(self, saved: SavedMap, initial: Goal | None) -> None:
        """Carry on mapping into a saved map (this pipeline built on its grid) — glassbot/resume.py."""
        self._prior = resume(saved, self.mapper, self.near, self.localizer, self.classes, initial=initial)
