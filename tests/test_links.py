"""The daemon's device link against the P3-DX emulator over a real pty: device trouble is retried, a
bug in the code that takes the data is not (the process must crash and be restarted, with the robot
stopped on the way out)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from glassbot.backoff import Backoff
from glassbot.drivers.arcos import Command
from glassbot.drivers.aria_p3dx import P3dx
from glassbot.links import DeviceLink
from glassbot.sim.clock import SimClock
from glassbot.sim.p3dx_emulator import P3dxEmulator, State
from glassbot.sim.robot import SimRobot
from glassbot.types import Odometry
from tests.fakes.poll import eventually
from tests.fakes.pty_faults import PtyFaultProxy


@pytest.fixture
async def emu(tmp_path: Path) -> AsyncIterator[P3dxEmulator]:
    async with P3dxEmulator(SimRobot(), SimClock(rate=2.0), pty_path=tmp_path / "p3dx", watchdog_s=4.0) as e:
        yield e


class Bug(Exception):
    """What a programming error in a data callback raises (a KeyError, a TypeError …)."""


async def test_a_bug_in_the_data_callback_stops_the_robot_and_is_raised_not_retried(
    emu: P3dxEmulator, tmp_path: Path
) -> None:
    commands: set[asyncio.Future[tuple[float, float]]] = set()
    stops_at_bug: list[int] = []
    link: DeviceLink[P3dx, Odometry]

    def on_odometry(odo: Odometry) -> None:
        if emu.robot.cmd_v > 0.1:
            stops_at_bug.append(emu.firmware.commands[Command.STOP])
            raise Bug("a bug while the robot drives")
        assert link.device is not None
        task = asyncio.ensure_future(link.device.set_velocity(0.2, 0.0))
        commands.add(task)
        task.add_done_callback(done)

    def done(task: asyncio.Future[tuple[float, float]]) -> None:
        commands.discard(task)
        if not task.cancelled():
            task.exception()  # a command racing the crash fails: the driver is closed

    link = DeviceLink(
        "base", lambda: P3dx(str(tmp_path / "p3dx")), lambda d: d.odometry(), on_odometry, Backoff(0.1, 0.2)
    )
    with pytest.raises(Bug):
        await asyncio.wait_for(link.run(), 15.0)  # before: reconnected around the bug forever
    assert link.connects == 1 and link.failures == 0
    assert emu.robot.cmd_v == 0.0
    assert emu.firmware.commands[Command.STOP] == stops_at_bug[0] + 1
    assert emu.firmware.state is State.WAIT  # the driver's close(): STOP, ENABLE 0, CLOSE


async def test_a_device_that_drops_is_reconnected(emu: P3dxEmulator, tmp_path: Path) -> None:
    async with PtyFaultProxy(tmp_path / "p3dx", tmp_path / "cable") as cable:
        link: DeviceLink[P3dx, Odometry] = DeviceLink(
            "base",
            lambda: P3dx(str(cable.link_path)),
            lambda d: d.odometry(),
            lambda _: None,
            Backoff(0.1, 0.2),
        )
        task = asyncio.create_task(link.run())
        try:
            await eventually(lambda: link.connected, "connected", within=10.0)
            cable.unplug()  # DeviceLost: the pty's reads fail
            await eventually(lambda: link.failures == 1, "the loss is noticed", within=10.0)
            cable.replug()
            await eventually(lambda: link.connects == 2 and link.connected, "reconnected", within=10.0)
            assert link.last_error is not None and "DeviceLost" in link.last_error
        finally:
            task.cancel()
            with pytest.raises(asyncio.CancelledError):
                await task
