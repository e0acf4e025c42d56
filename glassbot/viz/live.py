"""The daemon's hooks on foxglove-sdk: the live server and the recorder share one Context's channels.

Costs on the loop, per scan: a LaserScan (≈0.1 ms) only while someone (a viewer, a recording)
listens; the raw-byte records only while recording. The map, the panes and the path go out every
`viz.map_period_s` from a task of their own, so they never sit between a scan and its command.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import foxglove
import msgspec
from structlog.typing import EventDict, WrappedLogger

from glassbot import __version__, log
from glassbot.config import Config
from glassbot.mapper.factory import panes_of
from glassbot.types import LaserScan, Odometry, Pose2D, RawTap
from glassbot.viz import channels as vc
from glassbot.viz import topics
from glassbot.viz.hooks import VizError
from glassbot.viz.recorder import Recorder

if TYPE_CHECKING:
    from glassbot.daemon import Daemon
    from glassbot.mapping_pipeline import MapStep

_log = log.get_logger(__name__)

TICK_S = 0.25  # /status and the recorder's flush check


class FoxgloveViz:
    def __init__(self, cfg: Config) -> None:
        self.cfg = cfg
        self._ctx = foxglove.Context()
        self._ch = vc.Channels(self._ctx)
        self._server: Any = None
        rec = cfg.viz.record
        self._recorder: Recorder | None = None
        self._wall_offset = time.time() - time.monotonic()
        if rec.path is not None:
            self._recorder = Recorder(
                Path(rec.path),
                self._ctx,
                max_bytes=int(rec.max_file_mb * 1e6),
                flush_interval_s=rec.flush_interval_s,
                metadata={
                    "version": __version__,
                    "config": json.dumps(msgspec.to_builtins(cfg)),
                    "wall_minus_monotonic": repr(self._wall_offset),
                },
            )
        self._session = 0
        self._base_session = 0
        self._tap_errors = 0
        self._last_scan = -math.inf  # stamp of the last scan on /scan

    @property
    def url(self) -> str | None:
        if self._server is None:
            return None
        return f"ws://{self.cfg.viz.foxglove.host}:{self._server.port}"

    @property
    def files(self) -> list[str]:
        return [] if self._recorder is None else [str(p) for p in self._recorder.files]

    def _t(self, monotonic: float) -> Any:
        return vc.stamp(monotonic + self._wall_offset)

    # ---- life --------------------------------------------------------------------------------------

    def start(self) -> None:
        fx = self.cfg.viz.foxglove
        if fx.enabled:
            try:
                self._server = foxglove.start_server(
                    name="glassbot", host=fx.host, port=fx.port, context=self._ctx
                )
            except Exception as err:  # the SDK's own error type: the port is taken, the host unknown
                raise VizError(f"viz.foxglove: cannot listen on {fx.host}:{fx.port}: {err}") from None
            _log.info("foxglove live view", url=self.url)
        if self._recorder is not None:
            try:
                self._recorder.open()
            except OSError as err:
                self.close()
                raise VizError(f"viz.record.path: {err}") from None
        log.forwarders.append(self._forward_log)

    def close(self) -> None:
        if self._forward_log in log.forwarders:
            log.forwarders.remove(self._forward_log)
        if self._recorder is not None:
            self._recorder.close()
        if self._server is not None:
            self._server.stop()
            self._server = None

    # ---- per event ---------------------------------------------------------------------------------

    def tap(self, device: str) -> RawTap | None:
        self._session += 1
        session = self._session
        if device == "base":
            self._base_session = session
        vc.log_json(
            self._ch.session,
            {
                "device": device,
                "session": session,
                "stamp": time.monotonic(),
                "settings": self._settings(device),
            },
        )
        channel = self._ch.raw[device]

        def on_raw(direction: str, data: bytes, stamp: float) -> None:
            if not channel.has_sinks():
                return
            try:
                vc.log_json(channel, topics.raw_record(session, direction, data, stamp))
            except Exception as err:  # a driver's read loop must never see it
                self._tap_errors += 1
                if self._tap_errors == 1:
                    _log.error("raw bytes not recorded", device=device, error=repr(err))

        return on_raw

    def _settings(self, device: str) -> dict[str, Any]:
        """What the replay needs to decode a session as its driver did."""
        if device == "base":
            return topics.base_settings(self.cfg.base)
        lidar = self.cfg.lidar
        return {"host": lidar.host, "port": lidar.port}

    def mapped(self, step: MapStep) -> None:
        s = step.scan
        vc.log_json(
            self._ch.step,
            {
                "stamp": s.stamp,
                "scan_counter": s.scan_counter,
                "telegram_counter": s.telegram_counter,
                "robot": topics.pose_dict(step.robot),
                "moved": step.moved,
            },
        )

    def scan(self, scan: LaserScan) -> None:
        if scan.stamp - self._last_scan < self.cfg.viz.scan_period_s or not self._ch.scan.has_sinks():
            return
        self._last_scan = scan.stamp
        self._ch.scan.log(vc.scan_message(scan, self._t(scan.stamp)))

    def odometry(self, odo: Odometry, pose: Pose2D, odom_to_map: Pose2D, correction: Pose2D) -> None:
        vc.log_json(self._ch.odom, topics.odometry_record(self._base_session, odo, pose))
        t = self._t(odo.stamp)
        if self._ch.pose.has_sinks():  # where the daemon believes the robot is: matched, not odometry
            robot = correction.compose(pose)
            self._ch.pose.log(
                foxglove.messages.PoseInFrame(timestamp=t, frame_id=topics.MAP_FRAME, pose=vc.pose3(robot))
            )
        if self._ch.tf.has_sinks():
            m = self.cfg.lidar.mount
            self._ch.tf.log(
                foxglove.messages.FrameTransforms(
                    transforms=[
                        vc.transform(topics.MAP_FRAME, topics.ODOM_FRAME, correction.compose(odom_to_map), t),
                        vc.transform(topics.ODOM_FRAME, topics.BASE_FRAME, odo.pose, t),
                        vc.transform(topics.BASE_FRAME, topics.LASER_FRAME, Pose2D(m.x, m.y, m.theta), t),
                    ]
                )
            )

    def _forward_log(self, logger: WrappedLogger, name: str, event_dict: EventDict) -> EventDict:
        """A structlog processor (glassbot.log.forwarders): each log line on /log as well."""
        with contextlib.suppress(Exception):  # logging a failure to log would recurse
            if self._ch.log.has_sinks():
                self._ch.log.log(vc.log_message(event_dict, vc.stamp(time.time())))
        return event_dict

    # ---- the slow channels -------------------------------------------------------------------------

    async def run(self, daemon: Daemon) -> None:
        last_map = -math.inf
        period = self.cfg.viz.map_period_s
        while True:
            now = time.monotonic()
            if self._ch.status.has_sinks():
                vc.log_json(self._ch.status, daemon.status())
            if now - last_map >= period:
                last_map = now
                self.publish_map(daemon)
            if self._recorder is not None:
                self._recorder.tick(now)
            await asyncio.sleep(TICK_S)

    def publish_map(self, daemon: Daemon) -> None:
        t = self._t(time.monotonic())
        ch = self._ch
        if ch.map.has_sinks():
            ch.map.log(vc.grid_message(daemon.classes, daemon.mapper.layers(), daemon.grid, t))
        if ch.glass.has_sinks():
            ch.glass.log(vc.panes_message(panes_of(daemon.mapper), t))
        if ch.path.has_sinks():
            plan = daemon.plan
            latest = daemon.poses.latest()
            start = latest[1] if latest is not None and plan is not None else None
            ch.path.log(vc.path_message(start, plan.waypoints if plan is not None else (), t))
