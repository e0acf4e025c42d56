"""The P3dx driver under serial faults injected at the byte level between it and the emulator.

Each fault must end in either a driver that carries on (noise) or a clear error that names the
cause, never a hang; and the robot must end up stopped.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from glassbot.drivers.arcos import Command
from glassbot.drivers.aria_p3dx import P3dx
from glassbot.errors import DeviceLost, DeviceTimeout
from glassbot.sim.clock import SimClock
from glassbot.sim.p3dx_emulator import P3dxEmulator, State
from glassbot.sim.robot import SimRobot
from tests.fakes.poll import eventually
from tests.fakes.pty_faults import PtyFaultProxy


@pytest.fixture
async def emu(tmp_path: Path) -> AsyncIterator[P3dxEmulator]:
    async with P3dxEmulator(SimRobot(), SimClock(rate=2.0), pty_path=tmp_path / "robot", watchdog_s=1.0) as e:
        yield e


@pytest.fixture
async def proxy(emu: P3dxEmulator, tmp_path: Path) -> AsyncIterator[PtyFaultProxy]:
    async with PtyFaultProxy(tmp_path / "robot", tmp_path / "cable") as p:
        yield p


async def _drive(base: P3dx, sips: int, v: float = 0.2) -> None:
    """A live caller: `sips` odometry readings, commanding `v` at each."""
    n = 0
    async for _ in base.odometry():
        await base.set_velocity(v, 0.0)
        n += 1
        if n == sips:
            return


async def test_unplug_is_device_lost_and_replug_recovers_the_open_robot(
    emu: P3dxEmulator, proxy: PtyFaultProxy
) -> None:
    async with asyncio.timeout(15.0):
        base = P3dx(str(proxy.link_path))
        await base.connect()
        await _drive(base, 5)
        proxy.unplug()
        with pytest.raises(DeviceLost, match=r"link lost: .*disconnected"):
            await _drive(base, 100)
        with pytest.raises(DeviceLost):
            await base.set_velocity(0.2, 0.0)
        await base.close()
        # The robot, still open, hears nothing more: its watchdog stops it.
        await eventually(lambda: emu.firmware.watchdog_trips >= 1 and not emu.robot.moving, "watchdog stop")
        assert emu.firmware.state is State.OPEN

        proxy.replug()  # the daemon's job: a new driver on the same path
        async with P3dx(str(proxy.link_path)) as again:
            await _drive(again, 2, v=0.0)
            assert emu.robot.cmd_v == 0.0  # the stale 0.2 m/s did not come back
        assert emu.firmware.sessions == 2


async def test_a_second_client_on_the_port_is_refused_and_the_first_keeps_the_robot(
    emu: P3dxEmulator, tmp_path: Path
) -> None:
    # Two readers of one serial port each get part of the other's bytes: broken packets, a lost link.
    path = str(tmp_path / "robot")
    async with asyncio.timeout(15.0), P3dx(path) as base:
        await _drive(base, 2)
        with pytest.raises(DeviceLost, match="another program holds the port"):
            await P3dx(path).connect()
        await _drive(base, 10)
        assert base.connected and base.framer_stats["bad_checksum"] == base.framer_stats["bad_count"] == 0
    assert emu.firmware.sessions == 1


async def test_garbage_on_the_line_is_skipped(emu: P3dxEmulator, proxy: PtyFaultProxy) -> None:
    async with asyncio.timeout(15.0), P3dx(str(proxy.link_path)) as base:
        await _drive(base, 2)
        for _ in range(5):
            proxy.inject(os.urandom(60) + b"\xfa\xfb\x05\x32\x00")  # noise with fake headers in it
            await _drive(base, 1)
        stats = base.framer_stats
        assert stats["garbage_bytes"] >= 250 and stats["bad_checksum"] + stats["bad_count"] >= 1
        assert base.connected and base.failure is None


async def test_corrupt_checksums_are_dropped_and_then_named(emu: P3dxEmulator, proxy: PtyFaultProxy) -> None:
    async with asyncio.timeout(15.0), P3dx(str(proxy.link_path)) as base:
        await _drive(base, 2)
        proxy.corrupt_next(3)
        await _drive(base, 3)  # the stream goes on around the bad ones
        assert base.framer_stats["bad_checksum"] >= 3
        proxy.corrupt_next(10_000)  # now every SIP arrives broken
        with pytest.raises(DeviceTimeout, match="corrupt packets dropped"):
            await _drive(base, 100)
        await eventually(lambda: emu.robot.cmd_v == 0.0, "the driver's STOP reaches the robot")


async def test_sips_that_stop_are_a_timeout_and_the_robot_is_stopped(
    emu: P3dxEmulator, proxy: PtyFaultProxy
) -> None:
    async with asyncio.timeout(15.0), P3dx(str(proxy.link_path), lost_timeout_s=1.5) as base:
        await _drive(base, 5, v=0.3)
        assert emu.robot.cmd_v == pytest.approx(0.3)
        stops = emu.firmware.commands[Command.STOP]
        proxy.stop_downstream()
        with pytest.raises(DeviceTimeout, match=r"no SIP for .*nothing valid arrived"):
            await _drive(base, 100, v=0.3)
        with pytest.raises(DeviceTimeout):
            await base.set_velocity(0.3, 0.0)
        await eventually(
            lambda: emu.firmware.commands[Command.STOP] == stops + 1 and emu.robot.cmd_v == 0.0,
            "the driver still tells the robot to STOP",
        )
    assert emu.firmware.state is State.WAIT  # close() still got STOP, ENABLE 0, CLOSE through


async def test_sips_that_stall_and_return_keep_the_session_and_its_odometry(
    emu: P3dxEmulator, proxy: PtyFaultProxy
) -> None:
    # A link that stalls (a busy USB hub, a paused simulator) and comes back: the robot is stopped
    # meanwhile, and the odometry goes on counting in the same session, so what the robot rolled
    # during the stall is not lost (a new session counts from zero).
    async with asyncio.timeout(15.0), P3dx(str(proxy.link_path)) as base:
        await _drive(base, 5, v=0.3)
        stops = emu.firmware.commands[Command.STOP]
        before = emu.robot.odom_pose
        proxy.stop_downstream()
        await eventually(
            lambda: emu.firmware.commands[Command.STOP] == stops + 1, "the silent robot is sent STOP"
        )
        assert await base.set_velocity(0.3, 0.0) == (0.0, 0.0)  # no SIP, no motion
        await eventually(lambda: not emu.robot.moving, "the robot stops")
        proxy.resume_downstream()
        async with asyncio.timeout(5.0):
            odo = await anext(aiter(base.odometry()))
        assert base.connected and base.failure is None and emu.firmware.sessions == 1
        assert emu.robot.odom_pose.distance_to(before) > 0.1  # until STOP braked it, unseen
        # The session's odometry (counted from the robot's pose at OPEN, the origin) has it all.
        assert odo.pose.distance_to(emu.robot.odom_pose) < 0.005


async def test_a_false_header_does_not_stall_the_stream(emu: P3dxEmulator, proxy: PtyFaultProxy) -> None:
    async with asyncio.timeout(15.0), P3dx(str(proxy.link_path)) as base:
        await _drive(base, 2)
        proxy.inject(b"\xfa\xfb\xf9")  # claims a 252-byte packet; real SIPs follow inside it
        await _drive(base, 10)
        assert base.failure is None and base.framer_stats["packets"] > 10
