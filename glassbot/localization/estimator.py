"""The robot's pose in the map frame: odometry, corrected by matching each scan against the map.

The estimator keeps the correction ``map ← odom`` (a `Pose2D`); the pose of a scan is the correction
composed with odometry's pose at the scan's stamp. Each scan is matched (`matcher.match`) around that
prior, and the correction follows the match when it is confident: enough beams matched, enough of the
scan explained, a map with enough obstacle cells, and a jump no larger than odometry can have erred
since the last applied match (`jump_base_m/deg`, growing with the way driven and the turn, at most
`max_jump_m/deg`): the pose does not leap to another optimum of a map that is still changing. Matches
beyond that which agree with each other for `disagree_s` mean the robot was moved unseen: a wide
search. Along a direction the scan does not determine (a corridor's length) the correction stays as
it was.

After an outage (`relocalize`) the robot may have moved unseen: the next scans search a wide window
(`relocalize_m/deg`) instead, and until one matches the pose is not *trusted* — the daemon maps
nothing and holds the robot. After `relocalize_scans` scans without a match it carries on from
odometry, as it would without a map. A pose given by an operator (`set_pose`) is searched around the
same way; a map loaded without any pose is searched whole (`globally`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot import log
from glassbot.config import LocalizationConfig, Mount
from glassbot.localization import matcher
from glassbot.localization.field import MatchMap
from glassbot.localization.global_search import global_search
from glassbot.localization.matcher import Glass, Match, ScanPoints, Window
from glassbot.localization.targets import update_targets
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.pose_buffer import moved
from glassbot.types import LaserScan, Pose2D, wrap_angle

_log = log.get_logger(__name__)

# Cost per m² and rad² away from the prior: in tracking it picks the prior among equal scores (4 %
# at a cell); the wide search leans on it only a little (the prior is what odometry chained on).
TRACK_WEIGHTS = (2.0, 2.0)
WIDE_WEIGHTS = (0.2, 0.2)
# A global search takes a while on a big map (0.6 s on 50 m × 50 m, bench/bench_matcher.py), during
# which the loop stands: every 5 s at 25 Hz until it finds the pose (the robot is held meanwhile).
GLOBAL_EVERY_SCANS = 125
# A scan that did not match goes into the cells' echo statistics only while the robot (nearly) stands:
# a scan's stamp and odometry's disagree by milliseconds, which in a fast turn is a degree (0.8 rad/s
# × 20 ms) and driving a centimetre, and the first echoes of a cell are the ones it keeps
# (field.COUNT_CAP). Until the map has enough to match against, it is built from standing scans.
STANDING_TURN_RATE = 0.05  # rad/s
STANDING_SPEED = 0.02  # m/s


class State(enum.StrEnum):
    TRACKING = "tracking"
    RELOCALIZING = "relocalizing"  # a wide search around the prior
    GLOBAL = "global"  # a search of the whole map's free space


@dataclass(frozen=True, slots=True)
class Located:
    pose: Pose2D  # the robot's, in the map frame
    trusted: bool  # False while relocalising: neither map nor drive with it


class PoseEstimator:
    def __init__(
        self, spec: GridSpec, config: LocalizationConfig, mount: Mount, d_min: float, d_max: float
    ) -> None:
        self.spec = spec
        self.config = config
        self.set_mount(mount)
        self.d_min = d_min
        self.d_max = d_max
        self.map = MatchMap(spec, config.gate_m)
        self.correction = Pose2D()  # map ← odom
        self.state = State.TRACKING
        self.last: Match | None = None
        self.matched = False
        self._glass = Glass.none()
        self._free: npt.NDArray[np.bool_] | None = None  # where a global search looks
        self._attempts = 0
        self._reason = ""
        self._last_odom: tuple[float, Pose2D] | None = None
        self._standing = True  # by odometry between the last two scans
        self._driven_m = 0.0  # odometry's way and turn since the last applied match
        self._turned_rad = 0.0
        self._disagreeing: tuple[float, Pose2D] | None = None  # since when, the correction they ask
        self.stats = {
            "matches": 0,
            "rejected": 0,
            "beyond_reach": 0,
            "degenerate": 0,
            "relocalizations": 0,
            "gave_up": 0,
        }

    def set_mount(self, mount: Mount) -> None:
        """Where the laser sits on the robot (the matcher works on the laser's pose)."""
        self.mount = Pose2D(mount.x, mount.y, mount.theta)
        self._unmount = self.mount.inverse()

    # ---- per scan ------------------------------------------------------------------------------

    def locate(self, scan: LaserScan, odom: Pose2D) -> Located:
        """The robot's map-frame pose at `scan`, odometry saying `odom` (in the odometry frame)."""
        prior = self.correction.compose(odom)
        cfg = self.config
        self.matched = False
        if self._last_odom is not None:
            t0, p0 = self._last_odom
            turn, way = abs(wrap_angle(odom.theta - p0.theta)), odom.distance_to(p0)
            self._driven_m += way
            self._turned_rad += turn
            if scan.stamp > t0:
                dt = scan.stamp - t0
                self._standing = turn <= STANDING_TURN_RATE * dt and way <= STANDING_SPEED * dt
        self._last_odom = (scan.stamp, odom)
        if not cfg.enabled:
            return Located(prior, True)
        if self.map.cells < cfg.min_map_cells:
            if self.state != State.TRACKING:
                self._settle(f"the map has only {self.map.cells} obstacle cells: odometry alone")
            return Located(prior, True)
        pts = ScanPoints(scan, self.d_min, self.d_max, cfg.beam_stride)
        sensor = prior.compose(self.mount)
        m: Match | None
        if self.state == State.GLOBAL:
            self._attempts += 1
            if (self._attempts - 1) % GLOBAL_EVERY_SCANS:
                return Located(prior, False)
            m = global_search(self.map, pts, self._free_cells(), self._glass, cfg)
        else:
            m = matcher.match(self.map, pts, sensor, self._window(), glass=self._glass, config=cfg)
        self.last = m
        fits = m is not None and m.beams >= cfg.min_beams and m.score >= cfg.min_score
        if m is not None and fits and self.state == State.TRACKING and not self._within_reach(m):
            self.stats["beyond_reach"] += 1
            if self._moved_unseen(scan.stamp, m, odom):
                self.relocalize("the scans disagree with odometry")
                return Located(prior, False)
            fits = False
        else:
            self._disagreeing = None
        if fits:
            assert m is not None
            robot = m.constrained().compose(self._unmount)
            self.correction = robot.compose(odom.inverse())
            self.matched = True
            self._driven_m = self._turned_rad = 0.0
            self.stats["matches"] += 1
            self.stats["degenerate"] += bool(m.degenerate)
            if self.state != State.TRACKING:
                _log.info(
                    "relocalised", reason=self._reason, at=str(robot), score=round(m.score, 3), beams=m.beams
                )
                self.state = State.TRACKING
            return Located(robot, True)
        self.stats["rejected"] += 1
        if self.state == State.TRACKING:
            return Located(prior, True)
        if self.state == State.GLOBAL:
            if self._attempts == 1:
                _log.warning("the pose in the loaded map is not found: `glassbot pose set X Y THETA`")
            return Located(prior, False)  # a pose guessed in a loaded map would spoil it: wait
        self._attempts += 1
        if self._attempts >= cfg.relocalize_scans:
            self._settle(f"no match in {self._attempts} scans: odometry carries on")
            self.stats["gave_up"] += 1
            return Located(prior, True)
        return Located(prior, False)

    def update_map(
        self, scan: LaserScan, sensor: Pose2D, mapper: object, classes: npt.NDArray[np.int8]
    ) -> None:
        """After the mapper placed `scan` at `sensor`: its echoes into the cells' means, the new targets."""
        if not self.config.enabled:
            return
        if self.matched or self._standing:
            pts = ScanPoints(scan, self.d_min, self.d_max, 1)
            self.map.add_points(pts.px, pts.py, pts.n, sensor)
        self._glass = update_targets(self.map, mapper, classes)

    # ---- events --------------------------------------------------------------------------------

    def relocalize(self, reason: str) -> None:
        """The robot may have moved unseen: search wide around the current estimate from the next scan."""
        if self.state == State.GLOBAL:
            return
        self._begin(State.RELOCALIZING, reason)

    def set_pose(self, pose: Pose2D, odom: Pose2D, reason: str) -> None:
        """The robot is near `pose` (map frame) now, while odometry says `odom`: search around it."""
        self.correction = pose.compose(odom.inverse())
        self._begin(State.RELOCALIZING, reason)

    def search_globally(self, classes: npt.NDArray[np.int8], reason: str) -> None:
        """Nothing is known of the pose in this (loaded) map: search its free space."""
        self._free = (classes.reshape(-1) == CellClass.FREE).copy()
        self._begin(State.GLOBAL, reason)

    # ---- report and save -------------------------------------------------------------------------

    def status(self) -> dict[str, Any]:
        c, m = self.correction, self.last
        return {
            "state": str(self.state),
            "correction": {"x": round(c.x, 4), "y": round(c.y, 4), "theta": round(c.theta, 5)},
            "score": None if m is None else round(m.score, 3),
            "beams": None if m is None else m.beams,
            "matched": self.matched,
            "degenerate": [] if m is None else [[round(v, 3) for v in d] for d in m.degenerate],
            "map_cells": self.map.cells,
            **self.stats,
        }

    def layers(self) -> dict[str, npt.NDArray[Any]]:
        return self.map.layers()

    def restore(
        self, layers: dict[str, npt.NDArray[Any]], mapper: object, classes: npt.NDArray[np.int8]
    ) -> None:
        """A saved map's echo statistics (when it has them) and the targets of its restored mapper."""
        if not self.map.restore(layers):
            _log.warning("the saved map has no echo statistics: its cells match at their centres")
        self._glass = update_targets(self.map, mapper, classes)

    def warm_up(self, scan: LaserScan, classes: npt.NDArray[np.int8]) -> None:
        """Run the wide and the global searches and a rebuild of the coarse field once (numba compiles
        them; one compiled inside the loop would stall it); the map is emptied (a warm-up's own)."""
        pts = ScanPoints(scan, self.d_min, self.d_max, self.config.beam_stride)
        cfg = self.config
        wide = Window(cfg.relocalize_m, math.radians(cfg.relocalize_deg), *WIDE_WEIGHTS)
        matcher.match(self.map, pts, self.correction, wide, glass=self._glass, config=cfg)
        free = (classes.reshape(-1) == CellClass.FREE).copy()
        global_search(self.map, pts, free, self._glass, cfg)
        self.map.update(np.full_like(classes, CellClass.FREE))  # targets removed: the field rebuilt

    # ---- inside ----------------------------------------------------------------------------------

    def _window(self) -> Window:
        cfg = self.config
        if self.state == State.TRACKING:
            return Window(cfg.search_m, math.radians(cfg.search_deg), *TRACK_WEIGHTS)
        return Window(cfg.relocalize_m, math.radians(cfg.relocalize_deg), *WIDE_WEIGHTS)

    def _within_reach(self, m: Match) -> bool:
        """The match moves the pose no more than odometry can have erred since the last applied one."""
        cfg = self.config
        reach_m = min(cfg.max_jump_m, cfg.jump_base_m + cfg.jump_per_m * self._driven_m)
        reach_rad = min(
            math.radians(cfg.max_jump_deg),
            math.radians(cfg.jump_base_deg)
            + cfg.jump_per_m * self._driven_m
            + cfg.jump_per_rad * self._turned_rad,
        )
        return not moved(m.prior, m.constrained(), reach_m, reach_rad)

    def _moved_unseen(self, stamp: float, m: Match, odom: Pose2D) -> bool:
        """Another match beyond reach: True once such matches have agreed for `disagree_s`."""
        cfg = self.config
        asked = m.constrained().compose(self._unmount).compose(odom.inverse())
        earlier = self._disagreeing
        if earlier is None or moved(earlier[1], asked, cfg.jump_base_m, math.radians(cfg.jump_base_deg)):
            self._disagreeing = (stamp, asked)  # the first of a run that agrees
            return False
        since = earlier[0]
        if stamp - since < cfg.disagree_s:
            return False
        _log.warning(
            "the scans disagree with odometry",
            by_m=round(asked.compose(odom).distance_to(self.correction.compose(odom)), 3),
            for_s=round(stamp - since, 2),
        )
        self._disagreeing = None
        return True

    def _free_cells(self) -> npt.NDArray[np.bool_]:
        if self._free is None:
            self._free = np.zeros(self.spec.width * self.spec.height, dtype=np.bool_)
        return self._free

    def _begin(self, state: State, reason: str) -> None:
        self.state = state
        self._attempts = 0
        self._reason = reason
        self.stats["relocalizations"] += 1
        _log.info("relocalising", reason=reason, search=str(state))

    def _settle(self, why: str) -> None:
        _log.warning("relocalisation abandoned", reason=self._reason, why=why)
        self.state = State.TRACKING
