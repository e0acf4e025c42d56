"""The daemon against both emulators in env1, as on the robot: the laser over a real TCP socket (through
a byte-level fault proxy), the base over a real pty, missions through the control socket."""

from __future__ import annotations

import asyncio
import contextlib
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pytest

from glassbot.config import Config, RobotConfig
from glassbot.control_client import ControlClient, ControlError
from glassbot.daemon import Daemon, warm_up
from glassbot.demo import daemon_config, follow_mission, run_mission
from glassbot.mapper import CellClass
from glassbot.mapper.mapfile import load_layers, load_ros_map
from glassbot.mapper.mapset import load_map
from glassbot.replanning import RefusedWay
from glassbot.sim.p3dx_emulator import P3dxFirmware
from glassbot.sim.robot import SimRobot
from glassbot.sim.runner import Endpoints, Simulation, SimulationThread
from glassbot.sim.world import World
from glassbot.types import Pose2D
from tests.fakes.poll import eventually
from tests.fakes.pty_faults import PtyFaultProxy
from tests.fakes.tcp_proxy import TcpProxy

pytestmark = pytest.mark.timeout(180)

MISSION_TIMEOUT_S = 120.0
GLASS_DOOR = Path(__file__).parent / "worlds" / "glass_door.yaml"
ALCOVE = Path(__file__).parent / "worlds" / "alcove.yaml"
CLOSET = Path(__file__).parent / "worlds" / "closet.yaml"
PASSAGE = Path(__file__).parent / "worlds" / "passage.yaml"
JAMB = Path(__file__).parent / "worlds" / "jamb.yaml"
NARROW = Path(__file__).parent / "worlds" / "narrow.yaml"


@dataclass
class Rig:
    sim: Simulation
    daemon: Daemon
    proxy: TcpProxy  # the laser's Ethernet cable
    cable: PtyFaultProxy  # the base's serial cable
    state_dir: Path
    cfg: Config
    task: asyncio.Task[None]

    async def restart(self, **daemon: object) -> None:
        """Stop the daemon (it saves its map) and start a new one, `daemon` changed in its config."""
        self.daemon.stopping.set()
        await asyncio.wait_for(self.task, 15)
        self.cfg = msgspec.structs.replace(
            self.cfg, daemon=msgspec.structs.replace(self.cfg.daemon, **daemon)
        )
        self.daemon = Daemon(self.cfg, state_dir=self.state_dir)
        self.task = asyncio.create_task(self.daemon.run())

    def goal(self, name: str = "destination") -> tuple[float, float]:
        g = self.sim.world.goals[name]
        return self.sim.world_to_odometry(g.x, g.y)


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm_up(Config())  # compile the kernels once, outside any event loop


@contextlib.asynccontextmanager
async def rig(
    tmp_path: Path,
    *,
    device_lost_timeout_s: float = 10.0,
    world: str | Path = "env1",
    mission_timeout_s: float = MISSION_TIMEOUT_S,
    plan_retry_s: float = 15.0,
    robot: RobotConfig | None = None,
    **daemon: object,
) -> AsyncIterator[Rig]:
    """Both emulators behind fault proxies and a daemon on them; `daemon` changes its daemon config,
    `robot` the footprint (the simulated robot's and the daemon's)."""
    sim = Simulation(World.load(world), base_pty=tmp_path / "p3dx", robot=robot)
    async with (
        SimulationThread(sim) as eps,
        TcpProxy(eps.lidar_host, eps.lidar_port) as proxy,
        PtyFaultProxy(eps.base_url, tmp_path / "cable") as cable,
    ):
        via_proxy = Endpoints(proxy.host, proxy.port, str(cable.link_path))
        cfg = daemon_config(Config(), via_proxy, tmp_path, mission_timeout_s)
        cfg = msgspec.structs.replace(
            cfg,
            safety=msgspec.structs.replace(cfg.safety, device_lost_timeout_s=device_lost_timeout_s),
            daemon=msgspec.structs.replace(cfg.daemon, plan_retry_s=plan_retry_s, **daemon),
            robot=robot if robot is not None else cfg.robot,
        )
        daemon = Daemon(cfg, state_dir=tmp_path)
        r = Rig(sim, daemon, proxy, cable, tmp_path, cfg, asyncio.create_task(daemon.run()))
        try:
            yield r
        finally:
            r.daemon.stopping.set()
            await asyncio.wait_for(r.task, 15)


async def test_mission_past_the_glass_reaches_the_goal_without_collision(tmp_path: Path) -> None:
    async with rig(tmp_path) as r:
        status = await run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30)
        mission = status["mission"]
        assert mission["state"] == "succeeded", mission
        assert r.sim.collisions == 0
        goal = r.sim.world.goals["destination"]
        true = r.sim.robot.true_pose
        assert abs(true.x - goal.x) < 0.35 and abs(true.y - goal.y) < 0.35
        # The way round the glass is longer than the straight line through it.
        assert r.sim.trail.length() > 1.5 * r.sim.world.start.distance_to(goal)
    # The map was saved at the mission's end and at shutdown, and loads as a ROS map.
    classes, grid = load_ros_map(tmp_path / "map.yaml")
    assert classes.shape == grid.shape
    _, layers = load_layers(tmp_path / "map.npz")
    assert layers["sdc"].max() > 0


async def test_a_goal_that_stays_unreachable_is_approached_then_fails_after_plan_retry_s_with_the_reason(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    async with rig(tmp_path, world=CLOSET, plan_retry_s=15.0) as r:
        inside = r.goal()  # in a closet without a door
        seen: list[dict[str, Any]] = []
        status = await run_mission(r.daemon, inside, MISSION_TIMEOUT_S + 30, seen.append)
        mission = status["mission"]
        assert mission["state"] == "failed"
        assert mission["reason"] == "unreachable", mission
        assert "cannot be reached" in mission["detail"] and "no plan for 15 s" in mission["detail"]
        # Meanwhile the mission waited for a plan, and drove to the point nearest the goal the map let
        # it reach, in front of the closet's west wall (x = 3.5), clear of it (0.43 m, the
        # circumscribed radius + margin, from where in its cell the wall may be); there it stood
        # still, and the log said so.
        waiting = [s for s in seen if s["state"] == "planning"]
        assert any(s["approach"] is not None for s in waiting), "the mission never approached the goal"
        assert all(s["command"]["v"] == 0.0 for s in waiting if s["approach"] is None)
        assert "no plan: holding the robot, waiting for the map to change" in caplog.text
        assert "waiting at the approach point" in caplog.text
        true, goal = r.sim.robot.true_pose, r.sim.world.goals["destination"]
        assert 3.5 - 0.9 < true.x < 3.5 - 0.31 and abs(true.y - goal.y) < 0.3
        assert true.distance_to(r.sim.world.start) > 1.0
        assert r.sim.collisions == 0
        assert r.sim.robot.cmd_v == 0.0


async def test_a_way_the_stopping_box_keeps_refusing_ends_in_unreachable_not_a_standstill(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    # Planned through a passage that the stopping box, as wide as the robot, never lets it into.
    # Before: it stood at the entrance, replanning the same way twice a second, until the timeout.
    wide = RobotConfig(width_m=0.70, length_m=0.40, front_m=0.15)
    async with rig(tmp_path, world=PASSAGE, robot=wide, plan_retry_s=10.0) as r:
        status = await run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30)
        mission = status["mission"]
        assert mission["state"] == "failed" and mission["reason"] == "unreachable", mission
        assert mission["elapsed_s"] < 60.0  # the refusal (3 s), then plan_retry_s, not the timeout
        assert "the stopping box keeps refusing the planned way" in caplog.text
        # The passage is the only way: tried again, a bounded number of times, then given up.
        assert caplog.text.count("the way the stopping box refused is the only way") == RefusedWay.RETRIES
        assert r.sim.collisions == 0 and r.sim.robot.cmd_v == 0.0
        assert r.sim.robot.true_pose.x < 2.5  # it never entered the passage


async def test_beside_a_jamb_the_robot_turns_towards_its_goal_without_touching_it(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    # The short turn towards the goal would sweep the robot's rear-left corner through the jamb
    # (tests/worlds/jamb.yaml). Before: it turned on the spot and hit it (`bumper`).
    async with rig(tmp_path, world=JAMB) as r:
        status = await run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30)
        assert r.sim.collisions == 0
        assert status["mission"]["state"] == "succeeded", status["mission"]
        assert "no room to turn here: creeping" in caplog.text  # it made room first


async def test_with_no_room_to_turn_round_the_robot_holds_then_the_mission_fails_with_the_reason(
    tmp_path: Path,
) -> None:
    # A dead-end corridor too narrow to turn round in, the goal behind (tests/worlds/narrow.yaml).
    # Before: it turned on the spot and swept a corner into a wall (`bumper`).
    long = RobotConfig(length_m=0.80, width_m=0.38, front_m=0.40)
    async with rig(tmp_path, world=NARROW, robot=long, plan_retry_s=5.0) as r:
        status = await run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30)
        mission = status["mission"]
        assert r.sim.collisions == 0
        assert mission["state"] == "failed" and mission["reason"] == "unreachable", mission
        assert "no room to turn" in mission["detail"]
        assert mission["elapsed_s"] < 30.0  # plan_retry_s of holding, not the mission's timeout
        assert r.sim.robot.cmd_v == 0.0 and r.sim.robot.cmd_omega == 0.0


def push(robot: SimRobot, dx: float) -> None:
    """Someone pushes the standing robot `dx` straight ahead: it moves, and its wheels count it."""
    step = Pose2D(dx, 0.0, 0.0)
    robot.true_pose = robot.true_pose.compose(step)
    robot.odom_pose = robot.odom_pose.compose(step)


async def test_a_start_boxed_in_by_fresh_obstacles_waits_and_the_mission_then_succeeds(
    tmp_path: Path,
) -> None:
    async with rig(tmp_path, world=ALCOVE) as r:
        await eventually(
            lambda: r.daemon.lidar.connected and r.daemon.base.connected, "devices up", within=30
        )
        # The close-range layer maps the alcove's sides around the standing robot.
        await eventually(lambda: r.daemon.near.blocked.size >= 8, "the alcove is mapped", within=30)
        follow = asyncio.create_task(run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30))

        def waiting() -> bool:
            s = r.daemon.status()
            return s["state"] == "planning" and s["hold"] == "no_plan"

        await eventually(waiting, "the mission waits for a plan", within=10)
        mission = r.daemon.mission
        assert mission is not None and mission.reason is None  # not failed: waiting
        assert r.sim.robot.cmd_v == 0.0
        push(r.sim.robot, 1.0)  # out of the alcove
        status = await follow
        assert status["mission"]["state"] == "succeeded", status["mission"]
        assert r.sim.collisions == 0
        goal = r.sim.world.goals["destination"]
        true = r.sim.robot.true_pose
        assert abs(true.x - goal.x) < 0.35 and abs(true.y - goal.y) < 0.35


async def _drive_until_moving(r: Rig, min_v: float = 0.1) -> None:
    await eventually(lambda: r.sim.robot.v >= min_v, "the robot drives", within=60.0)


async def _stands(r: Rig) -> None:
    """Zero commanded reaches the robot, and it comes to rest."""
    robot = r.sim.robot
    await eventually(
        lambda: (robot.cmd_v, robot.cmd_omega, robot.v, robot.omega) == (0.0, 0.0, 0.0, 0.0),
        "the robot is commanded zero and stands",
        within=5.0,
    )


FAULTS: dict[str, Callable[[P3dxFirmware], None]] = {
    "bumper": lambda fw: fw.press_bumpers(front=0b00100),  # the middle front segment
    "stall": lambda fw: fw.hold_wheels(left=True, right=False),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
async def test_a_bumper_or_a_stall_in_the_sip_fails_the_mission_and_stops_the_robot(
    tmp_path: Path, fault: str
) -> None:
    async with rig(tmp_path) as r:
        follow = asyncio.create_task(run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30))
        await _drive_until_moving(r)
        FAULTS[fault](r.sim.base.firmware)  # in the SIP's stall/bumper word from the next cycle on
        status = await asyncio.wait_for(follow, 10.0)
        mission = status["mission"]
        assert mission["state"] == "failed"
        assert mission["reason"] == fault, mission
        assert fault in mission["detail"]
        await _stands(r)
        assert r.sim.collisions == 0


async def test_a_mission_over_its_time_limit_fails_with_timeout_and_stops(tmp_path: Path) -> None:
    async with rig(tmp_path, mission_timeout_s=1.0) as r:
        status = await run_mission(r.daemon, r.goal(), 30.0)
        mission = status["mission"]
        assert mission["state"] == "failed"
        assert mission["reason"] == "timeout", mission
        assert mission["elapsed_s"] >= 1.0
        await _stands(r)


async def test_pulling_the_laser_stops_the_robot_then_the_mission_recovers(tmp_path: Path) -> None:
    async with rig(tmp_path) as r:
        follow = asyncio.create_task(run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30))
        await _drive_until_moving(r)
        pulled = time.monotonic()
        plug_back = asyncio.create_task(r.proxy.reboot(2.0))  # the cable is out for 2 s
        await eventually(lambda: r.sim.robot.cmd_v == 0.0, "zero commanded", within=0.5, every=0.005)
        assert time.monotonic() - pulled < 0.5
        await plug_back
        status = await follow
        assert status["mission"]["state"] == "succeeded", status["mission"]
        assert r.sim.collisions == 0
        assert r.daemon.lidar.connects >= 2


def phantoms_in_front_of_the_glass(
    r: Rig, glass_y: float, reach_m: float = 0.3, *, echoes_only: bool = False
) -> list[tuple[float, float]]:
    """Obstacle cells of the daemon's map (in the world frame) farther than `reach_m` from every
    surface, on the robot's side (y below) of a glass line along x at `glass_y` (behind it the paper's
    mapper keeps mirror images of the walls in front, issue 12). With `echoes_only`, the cells that
    echoes made obstacles, not the panes the glass-aware mapper inferred from mirror images."""
    d = r.daemon
    obstacle = d.classes == CellClass.OBSTACLE
    if echoes_only:
        obstacle &= ~d.mapper.layers()["panes"].astype(bool)
    rows, cols = np.nonzero(obstacle)
    xs, ys = d.grid.cell_centres(rows, cols)
    start = r.sim.world.start
    c, s = math.cos(start.theta), math.sin(start.theta)
    wx, wy = start.x + c * xs - s * ys, start.y + s * xs + c * ys
    far = (r.sim.world.distance_to_surface(wx, wy) > reach_m) & (wy < glass_y - reach_m)
    return [(round(float(x), 2), round(float(y), 2)) for x, y in zip(wx[far], wy[far], strict=True)]


async def test_the_base_unplugged_for_3_s_while_driving_leaves_no_phantom_and_the_mission_succeeds(
    tmp_path: Path,
) -> None:
    # Down the corridor (12 m, glass to the offices on the north at y = 2): room to roll on unseen.
    async with rig(tmp_path, world="corridor") as r:
        follow = asyncio.create_task(run_mission(r.daemon, r.goal("far_end"), MISSION_TIMEOUT_S + 30))
        await _drive_until_moving(r, min_v=0.25)
        before = r.sim.robot.true_pose
        r.cable.unplug()  # the robot rolls on its last setpoint until its own 2 s watchdog stops it
        await asyncio.sleep(3.0)  # the outage itself
        rolled = before.distance_to(r.sim.robot.true_pose)
        assert rolled > 0.3  # unseen by the daemon
        relocalizations = r.daemon.localizer.stats["relocalizations"]
        r.cable.replug()
        await eventually(lambda: r.daemon.base.connects >= 2, "the daemon reconnects", within=15.0)

        def relocalised() -> bool:
            loc = r.daemon.localizer
            return loc.stats["relocalizations"] > relocalizations and loc.state == "tracking" and loc.matched

        await eventually(relocalised, "a scan matches the map again", within=10.0, every=0.005)
        believed = pose_in_world(r)
        assert believed.distance_to(r.sim.robot.true_pose) < 0.1  # not where the link was lost
        assert r.daemon.status()["localization"]["matched"] is True
        status = await follow
        assert status["mission"]["state"] == "succeeded", status["mission"]
        assert r.sim.collisions == 0
        # What an outage draws is echoes mapped from a wrong pose. A pane inferred off the glass line
        # is the glass-aware mapper's own error, with or without an outage: issue 12's phantom target
        # measures it (bench/bench_glass_targets.py), and the mission above had to get past it.
        assert phantoms_in_front_of_the_glass(r, glass_y=2.0, echoes_only=True) == []


async def test_a_pane_first_seen_closer_than_dmin_is_driven_round_and_a_restart_plans_round_it_at_once(
    tmp_path: Path,
) -> None:
    # The pane is 0.45 m ahead at the start: the paper's mapper drops every echo of it (D_min), the
    # safety box holds the robot in front of it, and without the close-range layer the mission would
    # stand there until its timeout.
    async with rig(tmp_path, world=GLASS_DOOR) as r:
        first = await run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30)
        assert first["mission"]["state"] == "succeeded", first["mission"]
        assert r.sim.collisions == 0
        assert r.daemon.near.blocked.size > 0
        goal = r.sim.world.goals["destination"]
        true = r.sim.robot.true_pose
        assert abs(true.x - goal.x) < 0.35 and abs(true.y - goal.y) < 0.35
        # Restarted on the map it saved, a daemon plans the way home round the pane before its first
        # scans could show the pane again (a new map would not know it).
        await r.restart(map=str(tmp_path / "map"))  # the first daemon saved it at shutdown
        d = r.daemon
        saved = load_map(tmp_path / "map")
        assert d.scans == 0
        obstacle = CellClass.OBSTACLE
        assert np.array_equal(
            d.classes == obstacle, saved.classes == obstacle
        )  # the old map, before any scan
        assert d.localizer.map.cells > 50 and saved.pose is not None
        await eventually(lambda: d.lidar.connected and d.base.connected, "devices up", within=30)
        await eventually(lambda: d.pose() is not None, "odometry", within=10)
        home = r.sim.world_to_odometry(0.7, 2.1)  # behind the start: the map frame is the first daemon's
        async with ControlClient(d.control.path) as client:
            scans = d.scans
            await client.call("mission.start", x=home[0], y=home[1])
        assert d.plan is not None and scans <= 3  # planned at once, on what the map already holds
        pose = d.pose()
        assert pose is not None
        straight = math.hypot(pose.x - home[0], pose.y - home[1])
        assert d.plan.length_m > 1.1 * straight  # round the glass, which a new map would not know
        await eventually(
            lambda: d.localizer.state == "tracking" and d.localizer.matched, "matched", within=10
        )
        believed = pose_in_world(r)
        assert believed.distance_to(r.sim.robot.true_pose) < 0.1
        relocalised = d.localizer.correction
        assert d.mission is not None
        second = await asyncio.wait_for(follow_mission(d, d.mission.id), MISSION_TIMEOUT_S + 30)
        assert second["mission"]["state"] == "succeeded", second["mission"]
        assert r.sim.collisions == 0
        assert r.sim.robot.true_pose.distance_to(Pose2D(0.7, 2.1)) < 0.35
        # The base's odometry ran on from the first daemon's session (heading and all): read from
        # where the robot stood along its own heading, it needed no more than small corrections.
        assert d.localizer.correction.distance_to(relocalised) < 0.1


def pose_in_world(r: Rig) -> Pose2D:
    pose = r.daemon.pose()
    assert pose is not None
    return r.sim.world.start.compose(pose)


async def test_a_laser_that_stays_away_fails_the_mission_clearly(tmp_path: Path) -> None:
    async with rig(tmp_path, device_lost_timeout_s=1.5) as r:
        follow = asyncio.create_task(run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30))
        await _drive_until_moving(r)
        down = asyncio.create_task(r.proxy.reboot(30.0))
        status = await follow
        down.cancel()
        mission = status["mission"]
        assert mission["state"] == "failed"
        assert mission["reason"] == "device_lost"
        assert "lidar" in mission["detail"]
        assert r.sim.robot.cmd_v == 0.0


async def _devices_up(sock: Path) -> bool:
    with contextlib.suppress(ControlError):
        async with ControlClient(sock) as client:
            status = await client.call("status")
            return bool(status["lidar"]["connected"] and status["base"]["connected"])
    return False


async def eventually_async(condition: Callable[[], Awaitable[bool]], what: str, within: float) -> None:
    async with asyncio.timeout(within):
        while not await condition():  # noqa: ASYNC110 (polling another process)
            await asyncio.sleep(0.2)


async def test_sigterm_during_a_mission_stops_the_robot_and_saves_the_map(tmp_path: Path) -> None:
    sim = Simulation(World.load("env1"), base_pty=tmp_path / "p3dx")
    async with SimulationThread(sim) as eps:
        cfg = daemon_config(Config(), eps, tmp_path, MISSION_TIMEOUT_S)
        config_file = tmp_path / "glassbot.yaml"
        config_file.write_text(msgspec.yaml.encode(cfg).decode())
        notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)  # stands in for systemd
        notify.bind(str(tmp_path / "notify"))
        notify.setblocking(False)
        messages: list[str] = []
        # Read as systemd does, at once: an unread datagram socket holds only ~10 messages.
        asyncio.get_running_loop().add_reader(
            notify.fileno(), lambda: messages.append(notify.recv(4096).decode())
        )
        env = {**os.environ, "NOTIFY_SOCKET": str(tmp_path / "notify"), "WATCHDOG_USEC": "1000000"}
        proc = subprocess.Popen(  # noqa: ASYNC220 (started once; its output is read in a thread)
            [sys.executable, "-m", "glassbot", "daemon", "--config", str(config_file), "--log-json"],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            env=env,
        )
        try:
            sock = Path(cfg.daemon.socket_path or "")
            await eventually_async(lambda: _devices_up(sock), "the daemon is up with both devices", within=90)
            g = sim.world.goals["destination"]
            x, y = sim.world_to_odometry(g.x, g.y)
            async with ControlClient(sock) as client:
                await client.call("mission.start", x=x, y=y)
            await eventually(lambda: sim.robot.v >= 0.1, "the robot drives", within=60.0)
            proc.send_signal(signal.SIGTERM)
            out, _ = await asyncio.to_thread(proc.communicate, timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
        log = out.decode()
        assert proc.returncode == 0, log[-3000:]
        assert sim.robot.cmd_v == 0.0 and sim.robot.cmd_omega == 0.0
        assert not sim.base.firmware.motors_enabled  # close() sent ENABLE 0
        assert "stopping: commanding zero velocity" in log
        classes, grid = load_ros_map(tmp_path / "map.yaml")
        assert classes.shape == grid.shape
        await eventually(lambda: "STOPPING=1" in messages, "STOPPING=1 is read", within=2.0)
        asyncio.get_running_loop().remove_reader(notify.fileno())
        notify.close()
        assert any("READY=1" in m for m in messages), messages
        assert "WATCHDOG=1" in messages  # pinged while scans and SIPs were fresh
        assert messages[-1] == "STOPPING=1"
