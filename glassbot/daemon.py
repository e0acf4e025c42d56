"""The mission loop: one asyncio loop of scan → WDC/SDC update → replan → waypoint follow.

For each scan: the pose at scan time (odometry interpolated to the scan's stamp, plus the lidar
mount), the mapper update, a replan when needed, then safety and the follower's command to the
base. Device links, the control socket, sd_notify, safety and the follower live in their own
modules beside this one; this file is the loop that ties them together.
"""

from __future__ import annotations

import asyncio
import math
import os
import signal
import time
from pathlib import Path
from typing import Any

from glassbot import control, log, mapper, planner, safety
from glassbot.backoff import Backoff
from glassbot.config import Config
from glassbot.drivers.aria_p3dx import P3dx
from glassbot.drivers.sick_lms100 import Lms100
from glassbot.follower import Follower
from glassbot.links import DeviceLink
from glassbot.mapper.mapfile import save_map
from glassbot.mission import FailReason, Mission, MissionState
from glassbot.pose_buffer import PoseBuffer, moved
from glassbot.sdnotify import Notifier
from glassbot.types import LaserScan, Odometry, Pose2D

_log = log.get_logger(__name__)

SIP_PERIOD_S = 0.1  # the P3-DX sends a SIP every 100 ms
OFF_PATH_M = 0.5  # replan when the robot is this far from its path
REPLAN_MIN_INTERVAL_S = 0.5
STATUS_INTERVAL_S = 0.25


class Daemon:
    def __init__(self, cfg: Config, socket_path: Path | None = None, state_dir: Path | None = None) -> None:
        self.cfg = cfg
        self.grid = mapper.GridSpec.around(
            0.0, 0.0, cfg.mapper.width_m, cfg.mapper.height_m, cfg.mapper.resolution_m
        )
        self.mapper = mapper.TransparentMapper(self.grid, cfg.mapper)
        self.classes = self.mapper.classify()
        self.follower = Follower(cfg.follower)
        self.poses = PoseBuffer()
        self.mission: Mission | None = None
        self.plan: planner.Plan | None = None
        self.hold: safety.Hold | None = safety.Hold.NO_SCAN
        self.state_dir = state_dir or Path(
            os.environ.get("STATE_DIRECTORY", "/var/lib/glassbot").split(":")[0]
        )
        self.notifier = Notifier()
        self.stopping = asyncio.Event()
        self._scan: LaserScan | None = None
        self._scan_arrival: float | None = None
        self._scan_period = 1.0 / cfg.lidar.scan_frequency_hz
        self._scan_ready = asyncio.Event()
        self._odometry: Odometry | None = None
        self._odometry_arrival: float | None = None
        self._last_sensor_pose: Pose2D | None = None
        self._last_replan = -math.inf
        self._last_command = (0.0, 0.0)
        self._last_tick: float | None = None
        self.scans = 0
        sc = cfg.safety
        self.lidar = DeviceLink(
            "lidar",
            lambda: Lms100.from_config(cfg.lidar),
            lambda dev: dev.scans(),
            self._on_scan,
            Backoff(sc.reconnect_initial_s, sc.reconnect_max_s),
        )
        self.base = DeviceLink(
            "base",
            lambda: P3dx.from_config(cfg.base),
            lambda dev: dev.odometry(),
            self._on_odometry,
            Backoff(sc.reconnect_initial_s, sc.reconnect_max_s),
        )
        self.control = control.ControlServer(
            Path(cfg.daemon.socket_path)
            if cfg.daemon.socket_path
            else (socket_path or control.default_socket_path()),
            {
                "status": self._rpc_status,
                "mission.start": self._rpc_start,
                "mission.abort": self._rpc_abort,
                "map.save": self._rpc_map_save,
            },
        )

    # ---- the loop ---------------------------------------------------------------------------------

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, self.stopping.set)
        try:
            async with asyncio.TaskGroup() as tg:
                tasks = [tg.create_task(self.lidar.run()), tg.create_task(self.base.run())]
                await self.control.start()
                tasks.append(tg.create_task(self._announce()))
                tasks.append(tg.create_task(self._publish_status()))
                loop_task = tg.create_task(self._mission_loop())
                await self.stopping.wait()
                _log.info("stopping: commanding zero velocity")
                loop_task.cancel()
                await self._command(0.0, 0.0, hold=None)
                if self.mission is not None and self.mission.state.active:
                    self.mission.finish(MissionState.ABORTED, "shutdown", "the daemon was stopped")
                for t in tasks:
                    t.cancel()
        finally:
            for sig in (signal.SIGTERM, signal.SIGINT):
                loop.remove_signal_handler(sig)
            await self._shutdown()

    async def _mission_loop(self) -> None:
        while True:
            try:
                await asyncio.wait_for(
                    self._scan_ready.wait(), self.cfg.safety.stale_scan_periods * self._scan_period
                )
            except TimeoutError:
                await self._command_hold(safety.Hold.STALE_SCAN if self._scan else safety.Hold.NO_SCAN)
                continue
            self._scan_ready.clear()
            scan = self._scan
            assert scan is not None
            await self.step(scan)

    async def step(self, scan: LaserScan) -> None:
        """One scan through the pipeline: pose → map → plan → safety → command."""
        self.scans += 1
        now = time.monotonic()
        dt = min(0.2, now - self._last_tick) if self._last_tick is not None else self._scan_period
        self._last_tick = now
        robot = self.poses.pose_at(scan.stamp)
        if robot is None:
            await self._command_hold(
                safety.Hold.NO_ODOMETRY if self._odometry is None else safety.Hold.STALE_ODOMETRY
            )
            return
        m = self.cfg.lidar.mount
        sensor = robot.compose(Pose2D(m.x, m.y, m.theta))
        has_moved = self._last_sensor_pose is not None and moved(
            self._last_sensor_pose,
            sensor,
            self.cfg.daemon.motion_threshold_m,
            self.cfg.daemon.motion_threshold_rad,
        )
        self.mapper.update(scan, sensor, has_moved)
        self._last_sensor_pose = sensor
        self.classes = self.mapper.classify()

        current = self.poses.latest()
        pose = current[1] if current else robot
        mission = self.mission
        if mission is None or not mission.state.active:
            await self._command(0.0, 0.0, hold=None)
            return
        if time.monotonic() - mission.started > self.cfg.daemon.mission_timeout_s:
            await self._end(MissionState.FAILED, FailReason.TIMEOUT, "the mission took too long")
            return
        if self._needs_replan(pose) and not self._replan(pose):
            return
        hold = self._safety_check(now, scan, pose)
        if hold in (safety.Hold.BUMPER, safety.Hold.STALL):
            await self._end(MissionState.FAILED, FailReason(hold.value), f"the base reports a {hold.value}")
            return
        cmd = self.follower.command(pose, dt)
        mission.distance_left_m = self.follower.distance_left(pose)
        if cmd.arrived:
            await self._end(MissionState.SUCCEEDED)
            return
        if hold is None and cmd.v > 0 and self._obstacle_ahead(scan, pose, cmd.v):
            hold = safety.Hold.OBSTACLE_AHEAD
            self._last_replan = -math.inf  # look for a way around on the next scan
        if hold is not None:
            self.follower.reset_motion()
            await self._command_hold(hold)
            return
        await self._command(cmd.v, cmd.omega, hold=None)

    # ---- pieces of a step -------------------------------------------------------------------------

    def _needs_replan(self, pose: Pose2D) -> bool:
        if self.plan is None:
            return True
        if time.monotonic() - self._last_replan < REPLAN_MIN_INTERVAL_S:
            return False
        return (
            self.plan.blocked_by(self._blocked()) or self.plan.distance_from_path(pose.x, pose.y) > OFF_PATH_M
        )

    def _replan(self, pose: Pose2D) -> bool:
        mission = self.mission
        assert mission is not None
        self._last_replan = time.monotonic()
        try:
            new = planner.plan(
                self.classes, (pose.x, pose.y), mission.goal, grid=self.grid, config=self.cfg.planner
            )
        except planner.Unreachable as err:
            self._fail_soon(FailReason.UNREACHABLE, str(err))
            return False
        except planner.GoalBlocked as err:
            self._fail_soon(FailReason.GOAL_BLOCKED, str(err))
            return False
        except planner.PlanError as err:
            self._fail_soon(FailReason.OUTSIDE_MAP, str(err))
            return False
        if self.plan is not None:
            mission.replans += 1
        self.plan = new
        self.follower.set_path(new.waypoints)
        mission.path = new.waypoints
        mission.state = MissionState.DRIVING
        _log.info(
            "planned", waypoints=len(new.waypoints), length_m=round(new.length, 2), replans=mission.replans
        )
        return True

    def _blocked(self) -> Any:
        return planner.blocked_cells(self.classes, self.cfg.planner)

    def _safety_check(self, now: float, scan: LaserScan, pose: Pose2D) -> safety.Hold | None:
        fresh = safety.Freshness(self._scan_arrival, self._scan_period, self._odometry_arrival, SIP_PERIOD_S)
        hold = safety.stale(self.cfg.safety, now, fresh)
        if hold is None and self._odometry is not None:
            hold = safety.base_fault(self._odometry)
        return hold

    def _obstacle_ahead(self, scan: LaserScan, pose: Pose2D, v: float) -> bool:
        sc = self.cfg.safety
        return safety.beam_ahead(sc, scan, self.cfg.lidar.mount, v) or safety.mapped_obstacle_ahead(
            sc, self.classes, self.grid, pose, v
        )

    async def _command(self, v: float, omega: float, hold: safety.Hold | None) -> None:
        self.hold = hold
        self._last_command = (v, omega)
        base = self.base.device
        if base is None:
            return  # nothing to command; the robot's watchdog stops it
        try:
            await base.set_velocity(v, omega)
        except Exception as err:  # the base link task notices and reconnects
            _log.warning("velocity command failed", error=str(err))

    async def _command_hold(self, hold: safety.Hold) -> None:
        if hold != self.hold:
            _log.warning("holding the robot still", reason=str(hold))
        await self._command(0.0, 0.0, hold=hold)
        self._check_device_loss()

    def _check_device_loss(self) -> None:
        mission = self.mission
        if mission is None or not mission.state.active:
            return
        limit = self.cfg.safety.device_lost_timeout_s
        for link in (self.lidar, self.base):
            if link.down_since is not None and time.monotonic() - link.down_since > limit:
                self._fail_soon(
                    FailReason.DEVICE_LOST,
                    f"the {link.name} has been unreachable for {limit:g} s ({link.last_error})",
                )

    def _fail_soon(self, reason: FailReason, detail: str) -> None:
        mission = self.mission
        if mission is not None and mission.state.active:
            _log.error("mission failed", reason=str(reason), detail=detail)
            mission.finish(MissionState.FAILED, str(reason), detail)
            self.plan = None
            self._save_map_quietly()

    async def _end(
        self, state: MissionState, reason: FailReason | None = None, detail: str | None = None
    ) -> None:
        await self._command(0.0, 0.0, hold=None)
        mission = self.mission
        if mission is None:
            return
        mission.finish(state, None if reason is None else str(reason), detail)
        self.plan = None
        log_fn = _log.info if state == MissionState.SUCCEEDED else _log.error
        log_fn("mission ended", **mission.summary())
        self._save_map_quietly()

    # ---- device callbacks ---------------------------------------------------------------------------

    def _on_scan(self, scan: LaserScan) -> None:
        arrival = time.monotonic()
        if self._scan_arrival is not None:
            # The period as the host sees it (a simulator may run faster than real time).
            self._scan_period = 0.9 * self._scan_period + 0.1 * min(
                1.0, max(0.005, arrival - self._scan_arrival)
            )
        self._scan = scan
        self._scan_arrival = arrival
        self._scan_ready.set()

    def _on_odometry(self, odo: Odometry) -> None:
        self._odometry = odo
        self._odometry_arrival = time.monotonic()
        self.poses.add(odo.stamp, odo.pose)
        if self.mission is not None and self.mission.state.active and self._last_odo_pose is not None:
            self.mission.driven_m += odo.pose.distance_to(self._last_odo_pose)
        self._last_odo_pose = odo.pose

    _last_odo_pose: Pose2D | None = None

    # ---- control socket ---------------------------------------------------------------------------

    async def _rpc_status(self, params: dict[str, Any]) -> dict[str, Any]:
        return self.status()

    async def _rpc_start(self, params: dict[str, Any]) -> dict[str, Any]:
        goal = control.params_xy(params)
        if self.mission is not None and self.mission.state.active:
            self.mission.finish(MissionState.ABORTED, "replaced", "a new mission was started")
        self.mission = Mission(goal=goal)
        self.plan = None
        current = self.poses.latest()
        if current is not None:
            self._replan(current[1])  # fail fast on a goal inside a wall or outside the map
            if not self.mission.state.active:
                raise control.RequestError(control.REFUSED, f"{self.mission.reason}: {self.mission.detail}")
        with log.bind(mission=self.mission.id):
            _log.info("mission started", goal=list(goal))
        return self.mission.summary()

    async def _rpc_abort(self, params: dict[str, Any]) -> dict[str, Any]:
        if self.mission is None or not self.mission.state.active:
            raise control.RequestError(control.REFUSED, "no mission is running")
        await self._end(MissionState.ABORTED, None, "aborted by request")
        return self.mission.summary()

    async def _rpc_map_save(self, params: dict[str, Any]) -> dict[str, Any]:
        path = params.get("path")
        if not isinstance(path, str) or not path:
            raise control.RequestError(
                control.INVALID_PARAMS, "map.save needs {'path': 'file stem or .yaml'}"
            )
        written = self.save_map(Path(path))
        return {"written": [str(p) for p in written]}

    def status(self) -> dict[str, Any]:
        latest = self.poses.latest()
        pose = latest[1] if latest else None
        return {
            "state": str(self.mission.state) if self.mission else str(MissionState.IDLE),
            "mission": self.mission.summary() if self.mission else None,
            "hold": None if self.hold is None else str(self.hold),
            "pose": None if pose is None else {"x": pose.x, "y": pose.y, "theta": pose.theta},
            "command": {"v": self._last_command[0], "omega": self._last_command[1]},
            "scans": self.scans,
            "lidar": self.lidar.status(),
            "base": self.base.status(),
        }

    async def _publish_status(self) -> None:
        while True:
            self.control.publish("status", self.status())
            await asyncio.sleep(STATUS_INTERVAL_S)

    async def _announce(self) -> None:
        """READY=1 once both devices are up; WATCHDOG=1 only while their data is fresh."""
        await self.lidar.up.wait()
        await self.base.up.wait()
        self.notifier.ready("lidar and base connected; control socket listening")
        _log.info("ready", socket=str(self.control.path))
        interval = Notifier.watchdog_interval()
        while interval is not None:
            fresh = safety.Freshness(
                self._scan_arrival, self._scan_period, self._odometry_arrival, SIP_PERIOD_S
            )
            if safety.stale(self.cfg.safety, time.monotonic(), fresh) is None:
                self.notifier.watchdog()
            await asyncio.sleep(interval)

    # ---- map and shutdown ---------------------------------------------------------------------------

    def save_map(self, path: Path) -> list[Path]:
        return save_map(path, self.grid, self.classes, self.mapper)

    def _save_map_quietly(self) -> None:
        try:
            written = self.save_map(self.state_dir / "map")
            _log.info("map saved", files=[str(p) for p in written])
        except OSError as err:
            _log.error("could not save the map", error=str(err), dir=str(self.state_dir))

    async def _shutdown(self) -> None:
        # The base link's exit already sent stop, ENABLE 0 and CLOSE (P3dx.close()).
        self.notifier.stopping()
        self._save_map_quietly()
        await self.control.close()
        self.notifier.close()
        _log.info("stopped")
