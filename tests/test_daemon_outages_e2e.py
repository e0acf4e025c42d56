"""The daemon through outages it must ride out: a laser rebooting (the systemd watchdog stays fed, the
daemon is not killed), and a simulator paused with SIGSTOP (the robot is held, then the mission goes on)."""

from __future__ import annotations

import asyncio
import re
import signal
import socket
import sys
from asyncio.subprocess import PIPE
from pathlib import Path

import pytest

from glassbot import safety
from glassbot.config import Config
from glassbot.daemon import Daemon, warm_up
from glassbot.demo import daemon_config, run_mission
from glassbot.sim.runner import Endpoints
from glassbot.sim.world import World
from tests.fakes.poll import eventually
from tests.test_daemon_e2e import MISSION_TIMEOUT_S, rig

pytestmark = pytest.mark.timeout(180)

LISTEN = re.compile(r"lidar at (?P<host>[\d.]+):(?P<port>\d+), base at (?P<base>\S+),")
STALE = {safety.Hold.STALE_SCAN, safety.Hold.STALE_ODOMETRY, safety.Hold.NO_SCAN, safety.Hold.NO_ODOMETRY}


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm_up(Config())  # compile the kernels once, outside any event loop


async def test_the_watchdog_is_fed_while_the_laser_reboots(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # systemd's side: a datagram socket, read at once as systemd does.
    notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    notify.bind(str(tmp_path / "notify"))
    notify.setblocking(False)
    messages: list[str] = []
    loop = asyncio.get_running_loop()
    loop.add_reader(notify.fileno(), lambda: messages.append(notify.recv(4096).decode()))
    monkeypatch.setenv("NOTIFY_SOCKET", str(tmp_path / "notify"))
    monkeypatch.setenv("WATCHDOG_USEC", "1000000")  # WatchdogSec=1s: a ping every 0.5 s
    monkeypatch.delenv("WATCHDOG_PID", raising=False)

    def pings() -> int:
        return messages.count("WATCHDOG=1")

    try:
        async with rig(tmp_path) as r:
            await eventually(lambda: pings() >= 1, "the first ping", within=60.0)
            down = asyncio.create_task(r.proxy.reboot(60.0))  # a laser reboot, longer than the test
            try:
                await eventually(lambda: r.daemon.lidar.failures >= 1, "the laser is lost", within=5.0)
                await eventually(lambda: r.daemon.hold in STALE, "the robot is held", within=5.0)
                before = pings()
                # Before: no ping at all while scans were stale, and systemd killed the daemon after
                # WatchdogSec, without saving its map.
                await eventually(lambda: pings() >= before + 4, "pings while the laser is down", within=10.0)
                assert not r.daemon.lidar.connected and r.daemon.hold in STALE
            finally:
                down.cancel()
    finally:
        loop.remove_reader(notify.fileno())
        notify.close()


async def test_a_paused_simulator_holds_the_robot_then_the_mission_goes_on(tmp_path: Path) -> None:
    argv = ["-m", "glassbot", "sim", "--world", "env1", "--lidar-port", "0", "--base-port", "0"]
    sim = await asyncio.create_subprocess_exec(sys.executable, *argv, "--log-level", "warning", stdout=PIPE)
    try:
        assert sim.stdout is not None
        async with asyncio.timeout(60):
            line = (await sim.stdout.readline()).decode()
        m = LISTEN.search(line)
        assert m is not None, line
        cfg = daemon_config(
            Config(), Endpoints(m["host"], int(m["port"]), m["base"]), tmp_path, MISSION_TIMEOUT_S
        )
        daemon = Daemon(cfg, state_dir=tmp_path)
        runner = asyncio.create_task(daemon.run())
        try:
            world = World.load("env1")
            goal = world.start.inverse().compose(world.goals["destination"])  # in the odometry frame
            follow = asyncio.create_task(run_mission(daemon, (goal.x, goal.y), MISSION_TIMEOUT_S + 30))
            await eventually(lambda: daemon.last_command[0] >= 0.1, "the robot drives", within=60.0)
            sim.send_signal(signal.SIGSTOP)
            try:
                await eventually(lambda: daemon.hold in STALE, "the robot is held", within=2.0)
                await asyncio.sleep(3.0)  # the pause itself
            finally:
                sim.send_signal(signal.SIGCONT)
            status = await follow
            mission = status["mission"]
            # Before: the base's session was dropped 0.5 s into the pause and a new one counted
            # odometry from zero, losing what the robot rolled meanwhile: the map went wrong around
            # the robot and the mission failed (start_blocked, unreachable).
            assert mission["state"] == "succeeded", mission
            assert daemon.base.connects == 1  # the same session, the same odometry
        finally:
            daemon.stopping.set()
            await asyncio.wait_for(runner, 15)
        sim.send_signal(signal.SIGTERM)
        async with asyncio.timeout(15):
            rest = (await sim.stdout.read()).decode()
            assert await sim.wait() == 0
        assert "stopped: 0 collisions" in rest
    finally:
        if sim.returncode is None:
            sim.kill()
            await sim.wait()
