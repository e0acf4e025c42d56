"""A recording through the daemon's codecs and `MapPipeline`, offline.

A glassbot recording is replayed as the daemon ran: its raw bytes are decoded again (glassbot.replay
.devices), and its /odom and /glassbot/step records say which odometry reading the daemon's loop took
and which scan its map took, in the loop's order (the loop skips a scan when it falls behind; a
driver's queue drops one when the loop is slow). With the recording's config that rebuilds the very
map the daemon saved. Every pose the replay computes is checked against the one the daemon recorded;
`mismatches` counts the differences (0 for a faithful replay).

A ROS 2 bag has no such records: every scan is mapped, once odometry past its stamp has arrived (so
its pose is interpolated), the rest at the end.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from mcap.exceptions import McapError

from glassbot import log
from glassbot.config import Config
from glassbot.mapping_pipeline import MapPipeline
from glassbot.replay import ros2
from glassbot.replay.devices import BaseDecoder, LidarDecoder
from glassbot.replay.recording import Cut, Meta, Record
from glassbot.types import LaserScan, Odometry, Pose2D
from glassbot.viz import topics

_log = log.get_logger(__name__)

PENDING = 256  # decoded scans/odometry waiting for the record that says the daemon took them


@dataclass(slots=True)
class ReplayStats:
    source: str = "none"  # "glassbot", "ros2" or "none" (nothing recognised)
    scans_decoded: int = 0
    scans_mapped: int = 0
    scans_unplaced: int = 0  # no odometry near the scan's stamp
    odometry_decoded: int = 0
    odometry_taken: int = 0
    # glassbot recordings: records naming a scan or a reading the bytes did not give, and poses that
    # differ from the daemon's (each 0 when the replay is faithful).
    steps_unmatched: int = 0
    odometry_unmatched: int = 0
    mismatches: int = 0
    restamped: int = 0  # scans found by their counters, given the daemon's stamp (a mid-session start)
    malformed: int = 0  # telegrams, SIPs and records that did not decode
    cut: list[str] = field(default_factory=list)  # files that end early, and where
    first_stamp: float | None = None
    last_stamp: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.__slots__}


class Replay:
    def __init__(self, cfg: Config) -> None:
        self.cfg = cfg
        self.pipeline = MapPipeline(cfg)
        self.stats = ReplayStats()
        self.trail: list[Pose2D] = []  # the robot at each mapped scan
        self._lidar: dict[int, LidarDecoder] = {}
        self._base: dict[int, BaseDecoder] = {}
        self._announced: set[int] = set()  # sessions whose start is in the recording
        self._scans: deque[LaserScan] = deque(maxlen=PENDING)
        self._odometry: deque[tuple[int, Odometry]] = deque(maxlen=PENDING)
        self._ros2: ros2.Ros2Decoder | None = None

    # ---- input ---------------------------------------------------------------------------------------

    def feed(self, item: Record | Meta | Cut) -> None:
        if isinstance(item, Cut):
            self.stats.cut.append(f"{item.path}: {item.error}")
            _log.warning("the recording ends early; replayed up to the cut", file=str(item.path))
        elif isinstance(item, Meta):
            if item.name == topics.METADATA_NAME:
                self.stats.source = "glassbot"
        else:
            try:
                if item.message_encoding == "cdr":
                    self._ros2_record(item)
                elif self.stats.source == "glassbot":
                    self._glassbot_record(item)
            except (ValueError, KeyError, TypeError, McapError) as err:  # a record that is not what it says
                self.stats.malformed += 1
                if self.stats.malformed == 1:
                    _log.warning("a record could not be decoded; skipped", topic=item.topic, error=repr(err))

    def finish(self) -> None:
        """The scans still waiting for odometry (ROS 2 bags) are mapped with what there is."""
        if self._ros2 is not None:
            while self._scans:
                self._map(self._scans.popleft())

    # ---- glassbot recordings -------------------------------------------------------------------------

    def _glassbot_record(self, rec: Record) -> None:
        topic = rec.topic
        if topic == topics.RAW_LIDAR:
            chunk = topics.RawChunk.of("lidar", rec.json())
            if chunk.direction == "rx":
                lidar = self._lidar.setdefault(chunk.session, LidarDecoder())
                before = lidar.malformed
                for scan in lidar.rx(chunk.data, chunk.stamp):
                    self._scans.append(scan)
                    self.stats.scans_decoded += 1
                self.stats.malformed += lidar.malformed - before
        elif topic == topics.RAW_BASE:
            self._base_chunk(topics.RawChunk.of("base", rec.json()))
        elif topic == topics.ODOM:
            self._taken_odometry(rec.json())
        elif topic == topics.STEP:
            self._step(rec.json())
        elif topic == topics.SESSION:
            d = rec.json()
            session = int(d["session"])
            self._announced.add(session)
            if d["device"] == "base":
                self._base[session] = BaseDecoder(d.get("settings") or {})
            else:
                self._lidar[session] = LidarDecoder()

    def _base_chunk(self, chunk: topics.RawChunk) -> None:
        base = self._base.get(chunk.session)
        if base is None:  # the recording starts inside this session (a rotated file)
            settings = topics.base_settings(self.cfg.base)
            base = self._base[chunk.session] = BaseDecoder(settings, streaming=True)
        before = base.bad_sips
        if chunk.direction == "tx":
            base.tx(chunk.data)
            return
        odos = base.expire(chunk.stamp) if chunk.direction == "expire" else base.rx(chunk.data, chunk.stamp)
        self.stats.malformed += base.bad_sips - before
        self.stats.odometry_decoded += len(odos)
        self._odometry.extend((chunk.session, o) for o in odos)

    def _taken_odometry(self, d: dict[str, Any]) -> None:
        session, stamp = int(d["session"]), d["stamp"]
        found = next(
            (i for i, (s, o) in enumerate(self._odometry) if s == session and o.stamp == stamp), None
        )
        if found is None:
            self.stats.odometry_unmatched += 1
            return
        for _ in range(found):
            self._odometry.popleft()  # readings the daemon never took
        _, odo = self._odometry.popleft()
        recorded = topics.pose_of(d["map"])
        if session not in self._announced and self.pipeline.frames.last is None:
            # A file that starts inside a session: its odometry counts from where this file begins,
            # so take the daemon's map frame from its record.
            self.pipeline.frames.last = recorded
        pose = self.pipeline.add_odometry(session, odo)
        self.stats.odometry_taken += 1
        if pose != recorded:
            self.stats.mismatches += 1

    def _step(self, d: dict[str, Any]) -> None:
        stamp = d["stamp"]
        pending = self._scans
        found = next((i for i, s in enumerate(pending) if s.stamp == stamp), None)
        restamp = False
        if found is None:
            # A file that starts inside a laser session has not seen the scans the driver fitted its
            # clock on: the same telegram, stamped otherwise. Take the daemon's stamp.
            counters = (d["scan_counter"], d["telegram_counter"])
            found = next(
                (i for i, s in enumerate(pending) if (s.scan_counter, s.telegram_counter) == counters), None
            )
            restamp = found is not None
        if found is None:
            self.stats.steps_unmatched += 1
            return
        for _ in range(found):
            pending.popleft()  # scans the daemon's loop skipped
        scan = pending.popleft()
        if restamp:
            scan = dataclasses.replace(scan, stamp=stamp)
            self.stats.restamped += 1
        robot = self._map(scan)
        if robot is not None and robot != topics.pose_of(d["robot"]):
            self.stats.mismatches += 1

    # ---- ROS 2 bags ------------------------------------------------------------------------------------

    def _ros2_record(self, rec: Record) -> None:
        if self._ros2 is None:
            self._ros2 = ros2.Ros2Decoder()
            self.stats.source = "ros2"
        dec = self._ros2
        name = rec.schema_name
        wanted = name in (ros2.LASER_SCAN, ros2.ODOMETRY) or (name == ros2.TF and rec.topic == "/tf_static")
        if not wanted:
            return
        msg = dec.decode(rec)
        if msg is None:
            return
        if name == ros2.TF:
            dec.tf_static(msg)
        elif name == ros2.ODOMETRY:
            odo = ros2.odometry(msg)
            dec.base_frame = dec.base_frame or str(msg.child_frame_id)
            self.stats.odometry_decoded += 1
            self.pipeline.add_odometry(0, odo)
            self.stats.odometry_taken += 1
            while self._scans and self._scans[0].stamp <= odo.stamp:
                self._map(self._scans.popleft())
        elif dec.scan_topic in (None, rec.topic):
            dec.scan_topic = rec.topic
            dec.scan_frame = dec.scan_frame or str(msg.header.frame_id)
            scan = ros2.laser_scan(msg)
            self.stats.scans_decoded += 1
            latest = self.pipeline.poses.latest()
            if latest is not None and latest[0] >= scan.stamp and not self._scans:
                self._map(scan)
            else:
                self._scans.append(scan)

    # ---- the map -----------------------------------------------------------------------------------------

    def _map(self, scan: LaserScan) -> Pose2D | None:
        if self._ros2 is not None and self.stats.scans_mapped == 0 and self.stats.scans_unplaced == 0:
            mount = self._ros2.mount()
            if mount is not None:
                self.pipeline.mount = mount
        step = self.pipeline.update(scan)
        if step is None or not step.trusted:  # no odometry yet, or the pose searched for after an outage
            self.stats.scans_unplaced += 1
            return None
        s = self.stats
        s.scans_mapped += 1
        s.first_stamp = scan.stamp if s.first_stamp is None else s.first_stamp
        s.last_stamp = scan.stamp
        self.trail.append(step.robot)
        return step.robot
