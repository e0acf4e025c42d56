"""The P3dx driver against the emulator, over a real pty and over TCP, the way the daemon uses it."""

from __future__ import annotations

import asyncio
import math
import os
import statistics
import time
import tty
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from glassbot.config import BaseConfig
from glassbot.drivers import arcos
from glassbot.drivers.arcos import Command
from glassbot.drivers.aria_p3dx import P3dx
from glassbot.errors import DeviceError, DeviceLost, DeviceTimeout
from glassbot.sim.clock import SimClock
from glassbot.sim.p3dx_emulator import P3dxEmulator, State
from glassbot.sim.robot import SimRobot
from glassbot.types import Odometry, Pose2D
from tests.fakes.poll import eventually
from tests.fakes.pty_faults import abandon_open_session


@pytest.fixture
def port(tmp_path: Path) -> Path:
    return tmp_path / "p3dx"


@pytest.fixture
async def emu(port: Path) -> AsyncIterator[P3dxEmulator]:
    # A 4 sim-s (2 s real) watchdog: margin for a loaded test machine; the tests of it set their own.
    async with P3dxEmulator(SimRobot(), SimClock(rate=2.0), pty_path=port, watchdog_s=4.0) as e:
        yield e


async def _odometry(base: P3dx, n: int = 1) -> list[Odometry]:
    out: list[Odometry] = []
    async with asyncio.timeout(5.0):
        async for odo in base.odometry():
            out.append(odo)
            if len(out) == n:
                return out
    return out


async def test_connect_names_the_robot_and_enables_the_motors(emu: P3dxEmulator, port: Path) -> None:
    async with asyncio.timeout(10.0), P3dx(str(port)) as base:
        assert base.identity is not None and base.identity.name == "glassbot-sim"
        assert base.params.subclass == "p3dx-sh" and base.params.dist_conv == 1.0
        assert base.config is not None and base.config.watchdog == 4000
        assert emu.firmware.motors_enabled
        first, second = await _odometry(base, 2)
        assert first.motors_enabled and not first.stalled and first.battery_v == pytest.approx(13.0)
        assert len(first.bumpers) == 10 and not first.bumped
        assert second.stamp > first.stamp
        assert first.pose.x == 0.0 and first.v == 0.0


async def test_set_velocity_drives_and_odometry_follows(emu: P3dxEmulator, port: Path) -> None:
    async with asyncio.timeout(10.0), P3dx(str(port)) as base:
        assert await base.set_velocity(0.3, 0.2) == pytest.approx((0.3, math.radians(11)))
        async for odo in base.odometry():
            await base.set_velocity(0.3, 0.2)  # a live caller, 10 Hz
            if odo.v >= 0.299:
                break
        assert odo.omega == pytest.approx(math.radians(11), abs=0.01)
        truth = emu.robot.odom_pose
        assert odo.pose.x == pytest.approx(truth.x, abs=0.05) and odo.pose.x > 0.1
        assert emu.firmware.commands[Command.VEL] >= 1 and emu.firmware.commands[Command.RVEL] >= 1


async def test_a_robot_whose_odometry_ran_on_reads_from_where_it_stands_along_its_own_heading(
    emu: P3dxEmulator, port: Path
) -> None:
    # The firmware counts from power-on, not from our connect: here it says (4, -2) facing 90°, as
    # after an earlier client drove it. Driving straight ahead must read straight ahead.
    emu.robot.reset_odometry(Pose2D(4.0, -2.0, math.pi / 2))
    async with asyncio.timeout(10.0), P3dx(str(port)) as base:
        (first,) = await _odometry(base, 1)
        assert first.pose == Pose2D(0.0, 0.0, 0.0)
        async for odo in base.odometry():
            await base.set_velocity(0.3, 0.0)
            if math.hypot(odo.pose.x, odo.pose.y) > 0.3:
                break
        await base.stop()
        assert odo.pose.y == pytest.approx(0.0, abs=0.01) and odo.pose.theta == pytest.approx(0.0, abs=0.01)
        moved = emu.robot.odom_pose
        assert odo.pose.x == pytest.approx(moved.y + 2.0, abs=0.05)  # the firmware's +y


async def test_odometry_is_stamped_when_the_robot_sampled_it_not_when_its_last_byte_came(
    emu: P3dxEmulator, port: Path
) -> None:
    # The emulator's pty takes a SIP's line time (47 ms for 45 bytes at 9600 baud). Turning at a
    # constant rate, the heading a SIP reports must be the robot's heading at the SIP's stamp.
    clock, robot = emu.clock, emu.robot
    lags: list[float] = []
    async with asyncio.timeout(15.0), P3dx(str(port)) as base:
        steady = 0
        async for odo in base.odometry():
            await base.set_velocity(0.0, 0.5)
            if robot.omega < 0.5 - 1e-9:
                continue  # still accelerating
            steady += 1
            if steady <= 3:
                continue  # SIPs sampled before the turn rate settled
            at_stamp = clock.now() - (time.monotonic() - odo.stamp) * clock.rate
            truth = robot.odom_pose.theta + robot.omega * (at_stamp - robot.t)
            error = math.remainder(odo.pose.theta - truth, math.tau)
            lags.append(error / (robot.omega * clock.rate))  # host seconds
            if len(lags) == 15:
                break
    assert abs(statistics.median(lags)) < 0.012, lags  # not corrected: about -0.047 s


async def test_velocity_is_clamped_to_the_configured_limits(emu: P3dxEmulator, port: Path) -> None:
    cfg = BaseConfig(port=str(port), max_v_m_s=0.4, max_omega_rad_s=0.5)
    async with asyncio.timeout(10.0), P3dx.from_config(cfg) as base:
        v, omega = await base.set_velocity(5.0, -9.0)
        assert (v, omega) == pytest.approx((0.4, -math.radians(29)))
        await eventually(
            lambda: (emu.robot.cmd_v, emu.robot.cmd_omega) == pytest.approx((0.4, -math.radians(29))),
            "the robot gets the clamped VEL and RVEL",
        )
        with pytest.raises(ValueError, match="finite"):
            await base.set_velocity(math.nan, 0.0)


async def test_a_stalled_caller_stops_the_robot_not_the_watchdog(emu: P3dxEmulator, port: Path) -> None:
    async with asyncio.timeout(10.0), P3dx(str(port), command_timeout_s=0.3) as base:
        await base.set_velocity(0.2, 0.0)
        await eventually(lambda: emu.robot.cmd_v == pytest.approx(0.2), "the robot takes the command")
        # The caller now hangs; the driver must command zero by itself.
        await eventually(lambda: emu.robot.cmd_v == 0.0, "the driver zeroes a stale setpoint", within=3.0)
        assert base.connected and emu.firmware.watchdog_trips == 0
        await base.set_velocity(0.1, 0.0)  # a caller that comes back can drive again
        await eventually(lambda: emu.robot.cmd_v == pytest.approx(0.1), "driving resumes")


async def test_pulse_keeps_the_firmware_watchdog_quiet(port: Path) -> None:
    async with (
        asyncio.timeout(10.0),
        P3dxEmulator(SimRobot(), SimClock(rate=2.0), pty_path=port, watchdog_s=0.8) as emu,
        P3dx(str(port)) as base,
    ):
        await _odometry(base, 24)  # 2.4 sim-s of idling, 3 watchdog periods
        assert emu.firmware.watchdog_trips == 0
        assert emu.firmware.commands[Command.PULSE] >= 4


async def test_stop_e_stop_and_reset_odometry(emu: P3dxEmulator, port: Path) -> None:
    async with asyncio.timeout(10.0), P3dx(str(port)) as base:
        await base.set_velocity(0.5, 0.0)
        async for odo in base.odometry():
            await base.set_velocity(0.5, 0.0)
            if odo.v > 0.2:
                break
        await base.e_stop()
        await eventually(lambda: emu.firmware.commands[Command.E_STOP] == 1, "the robot reads E_STOP")
        assert not emu.robot.moving
        await base.set_velocity(0.5, 0.0)
        await eventually(lambda: emu.robot.v > 0.05, "driving again")
        await base.stop()
        await eventually(lambda: emu.firmware.commands[Command.STOP] == 2, "STOP (one at connect, one now)")
        assert emu.robot.cmd_v == 0.0
        base.reset_odometry()
        odo = (await _odometry(base, 1))[0]
        assert odo.pose.x == pytest.approx(0.0, abs=0.06)  # only what it rolled since the reset


async def test_close_stops_disables_and_closes_the_robot(emu: P3dxEmulator, port: Path) -> None:
    base = P3dx(str(port))
    async with asyncio.timeout(10.0):
        await base.connect()
        await base.set_velocity(0.3, 0.0)
        await base.close()
        await base.close()  # idempotent
    assert emu.firmware.state is State.WAIT and not emu.firmware.motors_enabled
    assert emu.robot.cmd_v == 0.0
    assert emu.firmware.commands[Command.ENABLE] == 2 and emu.firmware.commands[Command.CLOSE] == 1
    with pytest.raises(DeviceLost, match="closed"):
        await base.set_velocity(0.1, 0.0)


async def test_odometry_iteration_ends_on_close(emu: P3dxEmulator, port: Path) -> None:
    async with asyncio.timeout(10.0):
        base = P3dx(str(port))
        await base.connect()
        seen = 0

        async def consume() -> None:
            nonlocal seen
            async for _ in base.odometry():
                seen += 1

        task = asyncio.create_task(consume())
        await eventually(lambda: seen >= 2, "odometry flows")
        await base.close()
        await task  # ends, no error


async def test_tcp_transport_against_the_emulators_port() -> None:
    robot = SimRobot()
    async with (
        asyncio.timeout(10.0),
        P3dxEmulator(robot, SimClock(), tcp_port=0) as emu,
    ):
        host, tcp_port = emu.tcp_address
        async with P3dx(f"tcp://{host}:{tcp_port}") as base:
            await base.set_velocity(0.2, 0.0)
            async for odo in base.odometry():
                await base.set_velocity(0.2, 0.0)
                if odo.v > 0.1:
                    break
        await eventually(lambda: emu.firmware.state is State.WAIT, "CLOSE ends the TCP session")


async def test_an_old_h8_p3dx_counts_in_0485_mm_units(port: Path) -> None:
    robot = SimRobot()
    async with (
        asyncio.timeout(10.0),
        P3dxEmulator(robot, SimClock(rate=2.0), pty_path=port, subclass="p3dx") as emu,
        P3dx(str(port), subclass="p3dx-sh") as base,  # the robot's SYNC2 subclass wins
    ):
        assert base.params.dist_conv == 0.485
        start = (await _odometry(base))[0].pose
        robot_start = emu.robot.odom_pose
        async for odo in base.odometry():
            await base.set_velocity(0.5, 0.0)
            if odo.pose.x - start.x > 0.3:
                break
        travelled = emu.robot.odom_pose.x - robot_start.x
        assert odo.pose.x - start.x == pytest.approx(travelled, abs=0.06)  # the SIP is ≤ 1 cycle old


async def test_a_half_open_robot_is_closed_and_reopened(emu: P3dxEmulator, port: Path) -> None:
    await abandon_open_session(port)
    assert emu.firmware.state is State.OPEN
    async with asyncio.timeout(10.0), P3dx(str(port)) as base:
        assert base.connected
        await _odometry(base, 2)
    assert emu.firmware.sessions == 2 and emu.robot.cmd_v == 0.0  # the old VEL 100 did not come back


async def test_hostbaud_switch_when_the_configpac_allows(emu: P3dxEmulator, port: Path) -> None:
    async with asyncio.timeout(10.0), P3dx(str(port), host_baud=38400) as base:
        assert base.baud == 38400 and emu.firmware.baud == 38400
        await _odometry(base, 3)
    assert emu.firmware.baud == 9600  # CLOSE restores the robot's rate


async def test_no_hostbaud_switch_when_autobaud_is_off(port: Path) -> None:
    async with (
        asyncio.timeout(10.0),
        P3dxEmulator(SimRobot(), SimClock(), pty_path=port, autobaud=False) as emu,
        P3dx(str(port), host_baud=38400) as base,
    ):
        assert base.baud == 9600 and emu.firmware.baud == 9600
        await _odometry(base)


async def test_a_robot_stuck_at_another_baud_is_closed_at_every_rate(emu: P3dxEmulator, port: Path) -> None:
    """Pitfall 5: a client switched the robot to 38400 and crashed; ours syncs at 9600."""
    await abandon_open_session(port, switch_to_baud=38400)
    assert emu.firmware.baud == 38400
    async with asyncio.timeout(10.0), P3dx(str(port), sync_timeout_s=0.2) as base:
        assert base.connected and base.baud == 9600
        await _odometry(base)
    assert emu.firmware.sessions == 2


async def test_motors_held_by_the_stop_button_fail_the_connect_clearly(emu: P3dxEmulator, port: Path) -> None:
    emu.firmware.press_stop_button()
    with pytest.raises(DeviceError, match="STOP button"):
        async with asyncio.timeout(10.0):
            await P3dx(str(port)).connect()
    assert emu.firmware.state is State.WAIT  # it closed the robot on the way out
    async with asyncio.timeout(10.0), P3dx(str(port), enable_motors=False) as base:
        odo = (await _odometry(base))[0]
        assert not odo.motors_enabled


async def test_nothing_answering_is_a_clear_timeout(tmp_path: Path) -> None:
    master, slave = os.openpty()  # a serial port with no robot on it
    try:
        link = tmp_path / "silent"
        link.symlink_to(os.ttyname(slave))
        with pytest.raises(DeviceTimeout, match="no answer to SYNC0 after 6 tries"):
            async with asyncio.timeout(10.0):
                await P3dx(str(link), sync_timeout_s=0.1).connect()
    finally:
        os.close(master)
        os.close(slave)


async def test_a_handshake_that_never_completes_times_out_naming_the_step(tmp_path: Path) -> None:
    """A peer that echoes SYNC0 and SYNC1 but never answers SYNC2."""
    master, slave = os.openpty()
    tty.setraw(slave)
    framer = arcos.Framer()

    def echo() -> None:
        for packet in framer.feed(os.read(master, 1024)):
            if packet[3] in (arcos.SYNC0, arcos.SYNC1):
                os.write(master, packet)

    loop = asyncio.get_running_loop()
    loop.add_reader(master, echo)
    try:
        link = tmp_path / "half-deaf"
        link.symlink_to(os.ttyname(slave))
        # Timeouts with room for a loaded machine: the echo of SYNC0 and SYNC1 must come back
        # within them for the failure to be the step that never answers.
        with pytest.raises(DeviceTimeout, match=r"no complete handshake within 3 s \(stuck at SYNC2\)"):
            async with asyncio.timeout(10.0):
                await P3dx(str(link), connect_timeout_s=3.0, sync_timeout_s=0.3).connect()
    finally:
        loop.remove_reader(master)
        os.close(master)
        os.close(slave)


async def test_a_missing_port_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(DeviceLost, match="cannot open"):
        await P3dx(str(tmp_path / "nope")).connect()
    with pytest.raises(ValueError, match="tcp://"):
        P3dx("udp://robot:8101")
