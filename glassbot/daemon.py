"""The mission loop: one asyncio loop of scan → WDC/SDC update → replan → waypoint follow.

For each scan: the pose at scan time (odometry interpolated to the scan's stamp, plus the lidar
mount), the mapper update, a replan when the map blocks the path or the robot left it, then the
safety checks and the follower's command to the base. Device links, the control socket, sd_notify,
safety and the follower live in their own modules beside this one; this file ties them together.

Frames: the map frame is the odometry frame of the first connection to the base (the robot starts
at (0, 0, 0)), or that of a saved map the daemon starts on (`daemon.map`). The pose the daemon maps
and drives with is odometry corrected by matching each scan against the map (glassbot/localization/);
after a reconnect of either device the next scans are searched for wider before anything is mapped.
The pose and map part of a step is `mapping_pipeline.MapPipeline`, which `glassbot replay` runs again
offline.
"""

from __future__ import annotations

import asyncio
import math
import os
import signal
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot import control, goals, log, mapper, planner, safety, turning, viz
from glassbot.backoff import Backoff
from glassbot.config import Config
from glassbot.drivers.aria_p3dx import P3dx
from glassbot.drivers.sick_lms100 import Lms100
from glassbot.follower import Follower, Room
from glassbot.links import DeviceLink
from glassbot.localization import PoseEstimator
from glassbot.mapper import mapset, mirror
from glassbot.mapper.geometry import supercover
from glassbot.mapping_pipeline import MapPipeline
from glassbot.mapsnapshot import MapSnapshot
from glassbot.mission import FailReason, Mission, MissionState
from glassbot.planner.surfaces import CellSurfaces
from glassbot.replanning import ObstacleAge, Outcome, PlanRetry, RefusedWay, goal_clearance, is_final
from glassbot.sdnotify import Heartbeat, Notifier, keep_alive
from glassbot.types import LaserScan, Odometry, Pose2D, wrap_angle

_log = log.get_logger(__name__)

SIP_PERIOD_S = 0.1  # the P3-DX sends a SIP every 100 ms
OFF_PATH_M = 0.5  # replan when the robot is this far from its grid path
REPLAN_MIN_INTERVAL_S = 0.5  # a map that changes every scan must not starve the follower
# The stopping box holding the robot this long, facing its waypoint (within FACING_RAD), refuses
# the way (glassbot/replanning.py, RefusedWay): long after the turn in place that frees a box off a
# jamb beside the way, and far short of a mission's timeout.
REFUSE_WAY_AFTER_S = 3.0
FACING_RAD = 0.1
STATUS_INTERVAL_S = 0.25


def _log_turn(choice: turning.Choice, target: tuple[float, float]) -> None:
    """Why a turn on the spot is not the plain short one (a hold says so itself: `_no_room`)."""
    if choice.move is turning.Move.CREEP:
        way = "ahead" if choice.sign > 0 else "back"
        _log.info("no room to turn here: creeping to where there is", way=way)
    elif choice.long_way(math.atan2(target[1], target[0])):
        _log.info("no room to turn the short way: turning the long way round")


def warm_up(cfg: Config) -> None:
    """Compile every numba kernel a step uses before the loop runs: compiling one inside the loop
    (seconds on a cold cache) would leave the robot on a stale command and the map behind."""
    mirror.compile_kernels()
    grid = mapper.GridSpec.around(0.0, 0.0, 6.0, 6.0, cfg.mapper.resolution_m)
    m = mapper.make_mapper(grid, cfg.mapper)
    ranges = np.full(1081, 2.0, dtype=np.float32)
    ranges[500:580] = 3.5  # something behind a gap, for the mirror kernels
    scan = LaserScan(ranges, -0.75 * math.pi, math.radians(0.25), 0.0, np.full(1081, 100, np.uint16))
    loc = PoseEstimator(grid, cfg.localization, cfg.lidar.mount, cfg.mapper.d_min_m, cfg.mapper.d_max_m)
    classes = m.classify()
    for i in range(40):  # a drive past a round room: runs, candidates, Algorithm 2, mirror votes
        pose = loc.locate(scan, Pose2D(0.05 * i, 0.0, 0.0)).pose
        m.update(scan, pose, i > 0)
        m.classify(out=classes)
        loc.update_map(scan, pose, m, classes)
    loc.warm_up(scan, classes)  # the wide and the global searches
    mapper.NearRangeObstacles(grid, cfg.mapper.d_min_m, 1).update(scan, Pose2D(0.0, 0.0, 0.0))  # its kernels
    m.layers()  # what a map save snapshots (the paper mapper's classes among them)
    supercover(0, 0, 1, 1, 2, 2, np.empty(8, dtype=np.int64))  # called from Python too (continuations)
    for surfaces in (None, CellSurfaces.unknown(grid.width * grid.height)):
        p = planner.plan(
            classes, (0.0, 0.0), (-1.0, 0.5), grid=grid, config=cfg.planner, robot=cfg.robot,
            surfaces=surfaces,
        )  # fmt: skip
        p.blocked_by(classes, begin=0)
    ObstacleAge(grid.shape).update(planner.blocked_cells(classes, cfg.planner), 0.0)


class Daemon:
    def __init__(self, cfg: Config, socket_path: Path | None = None, state_dir: Path | None = None) -> None:
        self.cfg = cfg
        dc, sc = cfg.daemon, cfg.safety
        # A saved map to start from (its grid is the map frame); MapFileError when it cannot be read.
        self.start_map = mapset.load_map(Path(dc.map)) if dc.map else None
        self.pipeline = MapPipeline(cfg, None if self.start_map is None else self.start_map.grid)
        # The pipeline's parts under the names the rest of the daemon (and its tests) read.
        p = self.pipeline
        self.grid, self.mapper, self.near, self.classes = p.grid, p.mapper, p.near, p.classes
        self.poses, self.localizer = p.poses, p.localizer
        if self.start_map is not None:
            p.resume(self.start_map, dc.initial_pose)
            _log.info("starting on a saved map", map=dc.map, state=str(self.localizer.state))
        if dc.goals_file:
            try:
                goals.load_goals(dc.goals_file)
            except goals.GoalsError as err:  # `goto --goal` says so too; the daemon runs on
                _log.error("the goals file cannot be used", error=str(err))
        self.follower = Follower(cfg.follower)
        self.mission: Mission | None = None
        self.plan: planner.Plan | None = None
        self.obstacle_age = ObstacleAge(self.grid.shape)  # how long each cell has been blocked
        self._retry = PlanRetry(dc.plan_retry_s)  # the mission's wait for a plan
        self._no_room_since: float | None = None  # a turn due with no room either way, since
        self._refusal = RefusedWay(self.grid.width * self.grid.height, REFUSE_WAY_AFTER_S)
        # While it waits, the point nearest the goal the robot drives to (planner.approach_point).
        self._approach: tuple[float, float] | None = None
        self._path_xy: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] = (np.zeros(0), np.zeros(0))
        self.hold: safety.Hold | None = safety.Hold.NO_SCAN
        state = state_dir or (Path(dc.state_dir) if dc.state_dir else None)
        self.state_dir = state or Path(os.environ.get("STATE_DIRECTORY", "/var/lib/glassbot").split(":")[0])
        self.notifier = Notifier()
        self.heartbeat = Heartbeat()  # the mission loop's: the systemd watchdog is pinged while it beats
        self.stopping = asyncio.Event()
        self.scans = 0
        # Seconds from a scan's arrival to the command it led to (the last 1000 scans).
        self.latencies: deque[float] = deque(maxlen=1000)
        self._scan: LaserScan | None = None
        self._scan_arrival: float | None = None
        self._scan_period = 1.0 / cfg.lidar.scan_frequency_hz
        self._scan_ready = asyncio.Event()
        self._odometry: Odometry | None = None
        self._odometry_arrival: float | None = None
        self._last_odo_pose: Pose2D | None = None  # in the odometry frame
        self._last_replan = -math.inf
        # The safety box held the robot: plan again from where it stands (at most every
        # REPLAN_MIN_INTERVAL_S), even when the old path is not blocked by the planner's rule.
        self._replan_now = False
        self._last_tick: float | None = None
        self.last_command = (0.0, 0.0)
        self._commanded_at = 0.0
        # The live view and the recorder (a stand-in that does nothing when both are off).
        self.viz = viz.open_viz(cfg)
        self.lidar: DeviceLink[Lms100, LaserScan] = DeviceLink(
            "lidar",
            lambda: Lms100.from_config(cfg.lidar, on_raw=self.viz.tap("lidar")),
            lambda dev: dev.scans(),
            self._on_scan,
            Backoff(sc.reconnect_initial_s, sc.reconnect_max_s),
        )
        self.base: DeviceLink[P3dx, Odometry] = DeviceLink(
            "base",
            lambda: P3dx.from_config(cfg.base, on_raw=self.viz.tap("base")),
            lambda dev: dev.odometry(),
            self._on_odometry,
            Backoff(sc.reconnect_initial_s, sc.reconnect_max_s),
        )
        path = socket_path or (Path(dc.socket_path) if dc.socket_path else control.default_socket_path())
        self.control = control.ControlServer(
            path,
            {
                "status": self._rpc_status,
                "mission.start": self._rpc_start,
                "mission.abort": self._rpc_abort,
                "map.save": self._rpc_map_save,
                "map.get": self._rpc_map_get,
                "pose.set": self._rpc_pose_set,
            },
            control.Limits.from_config(dc),
        )

    # ---- the loop ---------------------------------------------------------------------------------

    async def run(self) -> None:
        """Until SIGTERM/SIGINT (or `stopping` is set): then zero velocity, the map saved, devices closed."""
        # First: beside a running daemon (control_socket.SocketInUse) nothing may start, nor be saved.
        await self.control.start()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, self.stopping.set)
        try:
            self.viz.start()
            async with asyncio.TaskGroup() as tg:
                tasks = [
                    tg.create_task(self.lidar.run()),
                    tg.create_task(self.base.run()),
                    tg.create_task(self._announce()),
                    tg.create_task(self._publish_status()),
                    tg.create_task(self.viz.run(self)),
                    tg.create_task(self._mission_loop()),
                ]
                await self.stopping.wait()
                _log.info("stopping: commanding zero velocity")
                tasks.pop().cancel()  # the mission loop first: nothing may command motion after this
                await self._command(0.0, 0.0, hold=None)
                if self.mission is not None and self.mission.state.active:
                    self.mission.finish(MissionState.ABORTED, "shutdown", "the daemon was stopped")
                for t in tasks:
                    t.cancel()  # the base link's exit sends stop, ENABLE 0 and CLOSE (P3dx.close())
        finally:
            for sig in (signal.SIGTERM, signal.SIGINT):
                loop.remove_signal_handler(sig)
            self.notifier.stopping()
            await self._save_map_quietly()
            await self.control.close()
            self.viz.close()
            self.notifier.close()
            _log.info("stopped")

    async def _mission_loop(self) -> None:
        while True:
            self.heartbeat.beat()
            try:
                async with asyncio.timeout(self.cfg.safety.stale_scan_periods * self._scan_period):
                    await self._scan_ready.wait()
            except TimeoutError:
                await self._hold(safety.Hold.STALE_SCAN if self._scan else safety.Hold.NO_SCAN)
                continue
            self._scan_ready.clear()
            assert self._scan is not None and self._scan_arrival is not None
            arrival = self._scan_arrival
            await self.step(self._scan)
            # Until the command was handed to the base (its VEL/RVEL pacing is the manual's, not ours).
            self.latencies.append(self._commanded_at - arrival)
            self.viz.scan(self._scan)

    async def step(self, scan: LaserScan) -> None:
        """One scan through the pipeline: pose → map → plan → safety → command."""
        self.scans += 1
        now = time.monotonic()
        dt = min(0.2, now - self._last_tick) if self._last_tick is not None else self._scan_period
        self._last_tick = now
        # 1-2. Pose at scan time, the mapper's update and the cell classes the planner and safety read.
        mapped = self.pipeline.update(scan)
        if mapped is None:
            await self._hold(
                safety.Hold.NO_ODOMETRY if self._odometry is None else safety.Hold.STALE_ODOMETRY
            )
            return
        if not mapped.trusted:  # relocalising after an outage: nothing mapped, the robot waits
            await self._hold(safety.Hold.LOCALIZING)
            return
        self.viz.mapped(mapped)  # before any await: a recording must name every scan the map took
        robot = mapped.robot
        blocked = planner.blocked_cells(self.classes, self.cfg.planner)
        self.obstacle_age.update(blocked, now, revisable=self.pipeline.revisable())

        mission = self.mission
        if mission is None or not mission.state.active:
            await self._command(0.0, 0.0, hold=None)
            return
        pose = self.pose() or robot
        if mission.elapsed(now) > self.cfg.daemon.mission_timeout_s:
            await self._end(MissionState.FAILED, FailReason.TIMEOUT, "the mission took too long")
            return
        # 3. Replan when the map blocks the path ahead or the robot left it; without a plan, hold.
        outcome = self._replan(pose) if self._needs_replan(pose) else None
        if outcome is Outcome.FAILED:
            await self._end(MissionState.FAILED, mission.reason, mission.detail)
            return
        if self.plan is None:
            self.follower.reset_motion()
            await self._hold(safety.Hold.NO_PLAN)
            return
        # 4. Safety first, then the follower.
        hold = self._stale(now)
        if hold is None and self._odometry is not None:
            hold = safety.base_fault(self._odometry)
            if hold is not None:
                reason = safety.FAULT_REASONS[hold]
                await self._end(MissionState.FAILED, reason, f"the base reports a {reason}")
                return
        room = self._room_to_turn(scan, pose)
        cmd = self.follower.command(pose, dt, room)
        if self._approach is None:
            mission.distance_left_m = self.follower.distance_left(pose)
        if cmd.arrived:
            if self._approach is not None:  # as near as the map lets it: wait there
                _log.info("waiting at the approach point", at=[round(v, 2) for v in self._approach])
                self.plan, self._approach = None, None
                self.follower.reset_motion()
                await self._hold(safety.Hold.NO_PLAN)
                return
            await self._end(MissionState.SUCCEEDED)
            return
        if hold is None and cmd.v > 0 and not cmd.creeping:  # a creep has its own check: turning.py
            ahead = self._obstacle_ahead(scan, pose, cmd.v)
            if ahead is not None:
                # Face the waypoint, as far as the corners have room to (the box turns with the
                # robot, off a jamb beside the way it is to take).
                self.follower.stop_forward()
                turn = self.follower.turn_in_place(pose, dt, room)
                self._replan_now = True  # look for a way around from here
                if ahead != self.hold:
                    _log.warning("obstacle ahead: not driving forward", reason=str(ahead))
                self._refuse_if_held(now, pose, cmd.v)
                if not (turn.creeping or turn.held):
                    await self._command(0.0, turn.omega, hold=ahead)
                    return
                cmd = turn
        if cmd.held and hold is None:
            hold = safety.Hold.NO_ROOM_TO_TURN
            given_up = self._no_room(now, pose)
            if given_up is not None:
                await self._end(MissionState.FAILED, FailReason.UNREACHABLE, given_up)
                return
        elif not cmd.held:
            self._no_room_since = None
        self._refusal.released()
        if hold is not None:
            self.follower.reset_motion()
            self._last_replan = -math.inf  # look for a way around on the next scan
            await self._hold(hold)
            return
        await self._command(cmd.v, cmd.omega, hold=None)

    # ---- pieces of a step ---------------------------------------------------------------------------

    def pose(self) -> Pose2D | None:
        """The robot's latest pose in the map frame (the latest odometry, corrected)."""
        return self.pipeline.pose()

    def _needs_replan(self, pose: Pose2D) -> bool:
        if self.plan is None and self._retry.waiting_since is None:
            return True
        if time.monotonic() - self._last_replan < REPLAN_MIN_INTERVAL_S:
            return False
        if self.plan is None or self._approach is not None:
            return True  # no plan, or one to wait on: try for the goal again
        if self._replan_now:
            return True
        progress, off_path = self._progress(pose)
        return (
            off_path > OFF_PATH_M
            or self.plan.blocked_by(self._planning_classes(), begin=progress)
            or self.plan.repriced_by(self.pipeline.continuations(), begin=progress)
        )

    def _progress(self, pose: Pose2D) -> tuple[int, float]:
        """The index of the path cell nearest the robot, and how far the robot is from it (m)."""
        xs, ys = self._path_xy
        d2 = (xs - pose.x) ** 2 + (ys - pose.y) ** 2
        i = int(np.argmin(d2))
        return i, math.sqrt(float(d2[i]))

    def _replan(self, pose: Pose2D) -> Outcome:
        """Plan from `pose`. A failure the map may undo leaves the mission waiting without a plan
        (glassbot/replanning.py); a final one, or a wait too long, marks it failed with the reason."""
        mission = self.mission
        assert mission is not None
        mission.state = MissionState.PLANNING
        surfaces = self._map_surfaces()  # one map, one build: the goal's plan and the approach's
        try:
            new = self._plan(pose, mission.goal, surfaces)
        except planner.PlanError as err:
            retried = self._retry_refused_way(pose, mission.goal)
            if retried is None:
                outcome = self._no_plan(mission, err)
                if outcome is Outcome.WAITING:
                    self._approach_goal(pose, mission.goal, surfaces)
                return outcome
            new = retried
        self._follow(new)
        return Outcome.PLANNED

    def _retry_refused_way(self, pose: Pose2D, goal: tuple[float, float]) -> planner.Plan | None:
        """No way round what the stopping box refused: the plan through it, if it is the only way
        (RefusedWay.retry), else None."""
        forgotten = self._refusal.retry()
        if forgotten is None:
            return None
        try:
            new = self._plan(pose, goal, self._map_surfaces())
        except planner.PlanError:
            self._refusal.restore(forgotten)
            return None
        _log.warning(
            "the way the stopping box refused is the only way: trying it again",
            cells=int(forgotten.sum()),
            retry=self._refusal.retries,
            of=RefusedWay.RETRIES,
        )
        return new

    def _planning_classes(self) -> npt.NDArray[np.int8]:
        """The map the planner reads: the current classes, with the way the stopping box refused in
        this mission blocked (RefusedWay)."""
        refused = self._refusal.cells
        if not refused.any():
            return self.classes
        classes = self.classes.copy()
        classes.reshape(-1)[refused] = mapper.CellClass.OBSTACLE
        return classes

    def _plan(self, pose: Pose2D, goal: tuple[float, float], surfaces: CellSurfaces | None) -> planner.Plan:
        """A path on the current map (`surfaces`: `_map_surfaces()` of it); planner.PlanError when
        there is none. Changes nothing."""
        return planner.plan(
            self._planning_classes(),
            (pose.x, pose.y),
            goal,
            grid=self.grid,
            config=self.cfg.planner,
            robot=self.cfg.robot,
            surfaces=surfaces,
        )

    def _approach_goal(self, pose: Pose2D, goal: tuple[float, float], surfaces: CellSurfaces | None) -> None:
        """While the mission waits for a plan, drive towards the reachable point nearest the goal
        (planner.approach_gain_m nearer than the robot, to set out; on the way, any nearer): what
        blocks the goal may be withdrawn by the views from there (a pane inferred from mirror images),
        and the wait's clock runs on."""
        pc = self.cfg.planner
        try:
            point = planner.approach_point(
                self._planning_classes(), (pose.x, pose.y), goal, grid=self.grid, config=pc,
                robot=self.cfg.robot, surfaces=surfaces, min_gain_m=None if self._approach is None else 0.0,
            )  # fmt: skip
            new = None if point is None else self._plan(pose, point, surfaces)
        except planner.PlanError:
            point = new = None
        if point is None or new is None:
            if self._approach is not None:
                self.follower.reset_motion()
            self._approach = None
            return
        if self._approach is None:
            _log.info("approaching the goal while waiting", at=[round(v, 2) for v in point])
        self._approach = point
        self.plan = new
        self._path_xy = self.grid.cell_centres(new.path[:, 0], new.path[:, 1])
        self.follower.set_path(list(new.waypoints))

    def _map_surfaces(self) -> CellSurfaces | None:
        """`_surfaces` of every cell the current map blocks, as a plan reads them."""
        return self._surfaces(planner.blocked_cells(self._planning_classes(), self.cfg.planner))

    def _surfaces(self, blocked: npt.NDArray[np.bool_]) -> CellSurfaces | None:
        """Where in their cells the obstacles of `blocked` lie (planner.surfaces, cost mode only)."""
        pc = self.cfg.planner
        if not (pc.surfaces and pc.mode == "cost"):
            return None
        surfaces = self.pipeline.surfaces(blocked, pc.surface_margin_m)
        refused = np.flatnonzero(self._refusal.cells)
        return surfaces if surfaces is None or refused.size == 0 else surfaces.without_location(refused)

    def _surfaces_of(self, cells: npt.NDArray[np.int64]) -> CellSurfaces | None:
        """`_surfaces` of some cells (flat indices), as the safety box asks for them."""
        return self._surfaces(self._only(cells))

    def _echoes_of(self, cells: npt.NDArray[np.int64]) -> CellSurfaces | None:
        """Where the echoes of some obstacle cells (flat indices) fell, and the found panes in them."""
        return self.pipeline.surfaces(self._only(cells), 0.0, every_echo=True)

    def _only(self, cells: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
        """A grid mask of `cells` (flat indices)."""
        mask = np.zeros(self.grid.shape, dtype=np.bool_)
        mask.reshape(-1)[cells] = True
        return mask

    def _follow(self, new: planner.Plan) -> None:
        """Drive the current mission along `new`."""
        mission = self.mission
        assert mission is not None
        now = self._last_replan = time.monotonic()
        self._replan_now = False
        self._approach = None
        waited = self._retry.planned(now)
        if self.plan is not None:
            mission.replans += 1
        self.plan = new
        self._path_xy = self.grid.cell_centres(new.path[:, 0], new.path[:, 1])
        self.follower.set_path(list(new.waypoints))
        mission.state = MissionState.DRIVING
        _log.info(
            "planned",
            waypoints=len(new.waypoints),
            length_m=round(new.length_m, 2),
            replans=mission.replans,
            **({"waited_s": round(waited, 2)} if waited else {}),
        )

    def _final(self, err: planner.PlanError, now: float, *, running: bool) -> bool:
        """Whether waiting for the map cannot help (glassbot/replanning.py): at the mission's start,
        or while it `running`."""
        blockers = err.blockers if isinstance(err, planner.GoalBlocked) else ()
        established = self.obstacle_age.established(blockers, now, self.cfg.daemon.established_obstacle_s)
        return is_final(err, goal_established=established, running=running)

    def _no_plan(self, mission: Mission, err: planner.PlanError) -> Outcome:
        now = self._last_replan = time.monotonic()
        self._replan_now = False
        first = self._retry.waiting_since is None
        outcome = self._retry.failed(err, now, final=self._final(err, now, running=True))
        self.plan = None  # the old path is what failed: nothing to follow
        if outcome is Outcome.FAILED:
            waited = self._retry.waited(now)
            mission.reason = str(_fail_reason(err))
            mission.detail = f"{err} (no plan for {waited:.0f} s)" if waited else str(err)
        elif first:
            _log.warning(
                "no plan: holding the robot, waiting for the map to change",
                reason=str(_fail_reason(err)),
                error=str(err),
                give_up_after_s=self._retry.limit_s,
            )
        return outcome

    def _stale(self, now: float) -> safety.Hold | None:
        fresh = safety.Freshness(self._scan_arrival, self._scan_period, self._odometry_arrival, SIP_PERIOD_S)
        return safety.stale(self.cfg.safety, now, fresh)

    def _obstacle_ahead(self, scan: LaserScan, pose: Pose2D, v: float) -> safety.Hold | None:
        sc = self.cfg.safety
        reach = self.follower.distance_to_target(pose)  # the robot turns (or stops) there
        robot = self.cfg.robot
        if safety.beam_ahead(sc, scan, self.cfg.lidar.mount, v, robot=robot, reach=reach):
            return safety.Hold.OBSTACLE_AHEAD
        if safety.mapped_obstacle_ahead(
            sc, self.classes, self.grid, pose, v, robot=robot, reach=reach, surfaces=self._surfaces_of
        ):
            return safety.Hold.MAPPED_OBSTACLE_AHEAD
        return None

    def _room_to_turn(self, scan: LaserScan, pose: Pose2D) -> Room:
        """Which way a turn in place here has room to go: the scan's echoes and the map's obstacles
        near the robot (turning.py), gathered only when the follower asks."""
        robot = self.cfg.robot

        def room(target: tuple[float, float], going: turning.Choice | None) -> turning.Choice:
            near = turning.near_robot(
                scan,
                pose,
                mount=self.cfg.lidar.mount,
                classes=self.classes,
                grid=self.grid,
                robot=robot,
                surfaces=self._echoes_of,
            )
            choice = turning.choose(near, target, robot, going)
            if choice != going:
                _log_turn(choice, target)
            return choice

        return room

    def _no_room(self, now: float, pose: Pose2D) -> str | None:
        """A turn due has no room either way: held while the map may change (a replan may turn
        elsewhere), for as long as a mission waits for a plan; then why the mission fails."""
        at = [round(pose.x, 2), round(pose.y, 2)]
        if self._no_room_since is None:
            self._no_room_since = now
            _log.warning("no room to turn: a corner would sweep into something", at=at)
        elif now - self._no_room_since > self.cfg.daemon.plan_retry_s:
            return f"no room to turn on the spot at {at}: a corner of the robot would touch something"
        return None

    def _refuse_if_held(self, now: float, pose: Pose2D, v: float) -> None:
        """The box holds the robot: once it has faced its waypoint for REFUSE_WAY_AFTER_S, the cells
        under the box ahead of the robot's front are refused to the planner (RefusedWay)."""
        if self.follower.heading_error(pose) > FACING_RAD:
            self._refusal.released()  # still turning: the box moves with the robot
            return
        robot = self.cfg.robot
        reach = self.follower.distance_to_target(pose)
        rows, cols = safety.box_cells(
            self.cfg.safety, self.grid, pose, v, robot=robot, reach=reach, beyond_m=robot.front_m
        )
        ahead = np.unique(rows.astype(np.int64) * self.grid.width + cols)
        if self._refusal.held(now, ahead):
            _log.warning(
                "the stopping box keeps refusing the planned way: planning round it",
                cells=int(ahead.size),
                after_s=REFUSE_WAY_AFTER_S,
            )

    async def _command(self, v: float, omega: float, hold: safety.Hold | None) -> None:
        self.hold = hold
        self.last_command = (v, omega)
        self._commanded_at = time.monotonic()
        base = self.base.device
        if base is None:
            return  # nothing to command: the driver's command timeout and the robot's watchdog stop it
        try:
            await base.set_velocity(v, omega)
        except Exception as err:  # the base link notices the failure and reconnects
            _log.warning("velocity command failed", error=f"{type(err).__name__}: {err}")

    async def _hold(self, hold: safety.Hold) -> None:
        """Zero velocity for a reason; a mission whose device stays lost too long fails."""
        if hold != self.hold:
            _log.warning("holding the robot still", reason=str(hold))
        await self._command(0.0, 0.0, hold=hold)
        mission = self.mission
        if mission is None or not mission.state.active:
            return
        limit = self.cfg.safety.device_lost_timeout_s
        for link in (self.lidar, self.base):
            if link.down_since is not None and time.monotonic() - link.down_since > limit:
                detail = f"the {link.name} has been unreachable for over {limit:g} s ({link.last_error})"
                await self._end(MissionState.FAILED, FailReason.DEVICE_LOST, detail)
                return

    async def _end(self, state: MissionState, reason: str | None = None, detail: str | None = None) -> None:
        await self._command(0.0, 0.0, hold=None)
        mission = self.mission
        if mission is None or not mission.state.active:
            return
        mission.finish(state, None if reason is None else str(reason), detail)
        self.plan, self._approach = None, None
        with log.bind(mission=mission.id):  # an operator's abort is no fault: only failures are errors
            (_log.error if state == MissionState.FAILED else _log.info)("mission ended", **mission.summary())
        self.control.publish("status", self.status())
        await self._save_map_quietly()

    # ---- device callbacks -----------------------------------------------------------------------------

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
        # A new connection counts from zero again: the pipeline chains it onto the last pose.
        pose = self.pipeline.add_odometry(self.base.device, odo)
        self.viz.odometry(odo, pose, self.pipeline.frames.offset, self.localizer.correction)
        self._odometry = odo
        self._odometry_arrival = time.monotonic()
        if self.mission is not None and self.mission.state.active and self._last_odo_pose is not None:
            self.mission.driven_m += pose.distance_to(self._last_odo_pose)
        self._last_odo_pose = pose

    # ---- control socket -----------------------------------------------------------------------------

    async def _rpc_status(self, params: dict[str, Any]) -> dict[str, Any]:
        return self.status()

    async def _rpc_start(self, params: dict[str, Any]) -> dict[str, Any]:
        goal = self._goal_of(params)
        pose = self.pose()
        # Plan first when we know where we are: a goal inside a wall is refused in the reply, and a
        # refused goal leaves the running mission driving (with the ways its box refused).
        running = self._refusal
        lethal = planner.lethal_radius_m(self.cfg.planner, self.cfg.robot, self.grid.resolution)
        spare = goal_clearance(self.grid, goal, lethal)
        self._refusal = RefusedWay(self.grid.width * self.grid.height, REFUSE_WAY_AFTER_S, spare=spare)
        try:
            first = None if pose is None else self._plan(pose, goal, self._map_surfaces())
        except planner.PlanError as err:
            if self._final(err, time.monotonic(), running=False):
                self._refusal = running
                _log.warning(
                    "mission refused", goal=list(goal), reason=str(_fail_reason(err)), detail=str(err)
                )
                raise control.RequestError(control.REFUSED, f"{_fail_reason(err)}: {err}") from None
            first = None  # out of reach now, not for good: the mission waits for the map
        if self.mission is not None and self.mission.state.active:
            self.mission.finish(MissionState.ABORTED, "replaced", "a new mission was started")
        mission = self.mission = Mission(goal=goal)
        self.plan, self._approach = None, None
        self._retry = PlanRetry(self.cfg.daemon.plan_retry_s)
        self._no_room_since = None
        if first is not None:
            self._follow(first)
        with log.bind(mission=mission.id):
            _log.info("mission started", goal=list(goal))
        return mission.summary()

    def _goal_of(self, params: dict[str, Any]) -> tuple[float, float]:
        """{"x", "y"} in the map frame, or {"goal": NAME} from the goals file."""
        if "goal" not in params:
            return control.params_xy(params)
        name = params["goal"]
        if not isinstance(name, str):
            raise control.RequestError(control.INVALID_PARAMS, "goal must be a name from the goals file")
        try:
            goal = goals.goal_named(self.cfg.daemon.goals_file, name)
        except goals.GoalsError as err:
            raise control.RequestError(control.REFUSED, str(err)) from None
        return goal.x, goal.y

    async def _rpc_pose_set(self, params: dict[str, Any]) -> dict[str, Any]:
        x, y = control.params_xy(params)
        theta = params.get("theta", 0.0)
        if isinstance(theta, bool) or not isinstance(theta, int | float) or not math.isfinite(theta):
            raise control.RequestError(control.INVALID_PARAMS, "theta must be a finite number (radians)")
        latest = self.poses.latest()
        pose = Pose2D(x, y, wrap_angle(float(theta)))
        self.localizer.set_pose(pose, latest[1] if latest else Pose2D(), "pose set by request")
        return {"pose": {"x": pose.x, "y": pose.y, "theta": pose.theta}, **self.localizer.status()}

    async def _rpc_abort(self, params: dict[str, Any]) -> dict[str, Any]:
        mission = self.mission
        if mission is None or not mission.state.active:
            raise control.RequestError(control.REFUSED, "no mission is running")
        await self._end(MissionState.ABORTED, None, "aborted by request")
        return mission.summary()

    async def _rpc_map_save(self, params: dict[str, Any]) -> dict[str, Any]:
        """Written on the daemon's side (its /tmp is private): `glassbot map save` uses map.get."""
        path = control.params_path(params)
        try:
            written = await self.save_map(path)
        except OSError as err:
            raise control.RequestError(control.REFUSED, f"cannot write the map: {err}") from None
        return {"written": [str(p) for p in written]}

    async def _rpc_map_get(self, params: dict[str, Any]) -> dict[str, Any]:
        return await asyncio.to_thread(self.map_snapshot().to_wire)

    def status(self) -> dict[str, Any]:
        pose = self.pose()
        return {
            "state": str(self.mission.state) if self.mission else str(MissionState.IDLE),
            "mission": self.mission.summary() if self.mission else None,
            "hold": None if self.hold is None else str(self.hold),
            "approach": None if self._approach is None else [round(v, 3) for v in self._approach],
            "pose": None if pose is None else {"x": pose.x, "y": pose.y, "theta": pose.theta},
            "localization": self.localizer.status(),
            "command": {"v": self.last_command[0], "omega": self.last_command[1]},
            "scans": self.scans,
            "near_obstacles": int(self.near.blocked.size),
            "panes": [[round(v, 3) for pt in seg for v in pt] for seg in mapper.panes_of(self.mapper)],
            "latency_ms": _percentiles(self.latencies),
            "lidar": self.lidar.status(),
            "base": self.base.status(),
            "control": self.control.counters(),
        }

    async def _publish_status(self) -> None:
        while True:
            self.control.publish("status", self.status())
            await asyncio.sleep(STATUS_INTERVAL_S)

    async def _announce(self) -> None:
        """READY=1 once both devices are up; WATCHDOG=1 while the mission loop goes round (a device
        that is down is held for and reconnected, not a reason for systemd to kill the daemon)."""
        await self.lidar.up.wait()
        await self.base.up.wait()
        self.notifier.ready("lidar and base connected; control socket listening")
        _log.info("ready", socket=str(self.control.path))
        interval = Notifier.watchdog_interval()
        if interval is not None:
            await keep_alive(self.notifier, self.heartbeat, interval)

    # ---- the map ------------------------------------------------------------------------------------

    def map_snapshot(self) -> MapSnapshot:
        classes, layers = self.pipeline.snapshot()
        return MapSnapshot(self.grid, classes, layers, self.cfg.planner.candidates_blocked, self.pose())

    async def save_map(self, path: Path) -> list[Path]:
        """A snapshot of the map, written in a thread (fsync takes long enough to stall the loop)."""
        return await asyncio.to_thread(self.map_snapshot().write, path)

    async def _save_map_quietly(self) -> None:
        try:
            written = await self.save_map(self.state_dir / "map")
        except OSError as err:
            _log.error("could not save the map", error=str(err), dir=str(self.state_dir))
            return
        _log.info("map saved", files=[str(p) for p in written])


def _fail_reason(err: planner.PlanError) -> FailReason:
    return {
        planner.Unreachable: FailReason.UNREACHABLE,
        planner.GoalBlocked: FailReason.GOAL_BLOCKED,
        planner.StartBlocked: FailReason.START_BLOCKED,
    }.get(type(err), FailReason.OUTSIDE_MAP)


def _percentiles(samples: deque[float]) -> dict[str, float] | None:
    """p50/p99/max in milliseconds of the scan-to-command latencies."""
    if not samples:
        return None
    a = np.fromiter(samples, dtype=np.float64) * 1000.0
    return {
        "p50": round(float(np.percentile(a, 50)), 3),
        "p99": round(float(np.percentile(a, 99)), 3),
        "max": round(float(a.max()), 3),
    }


def write_map(
    path: Path,
    grid: mapper.GridSpec,
    classes: npt.NDArray[np.int8],
    layers: dict[str, npt.NDArray[Any]],
    candidates_blocked: bool,
    *,
    pose: Pose2D | None = None,
) -> list[Path]:
    """`path`.yaml + .pgm (ROS map_server) and `path`.npz (the counters and the robot's pose), as one
    save (mapset)."""
    return mapset.save_map(path, grid, classes, layers, candidates_blocked, pose=pose)
