"""The P3-DX emulator, byte by byte over a real pty (and TCP), as a bare ARCOS client sees it."""

from __future__ import annotations

import asyncio
import itertools
import math
import os
import signal
import sys
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from glassbot.drivers import arcos
from glassbot.drivers.arcos import Command
from glassbot.sim.clock import SimClock
from glassbot.sim.p3dx_emulator import SIMULATOR_SERIAL, FlashTops, P3dxEmulator, P3dxFirmware, State
from glassbot.sim.robot import SimRobot
from glassbot.types import Pose2D
from tests.fakes.poll import eventually
from tests.fakes.raw_arcos import RawPtyClient, RawTcpClient


def _link_exists(path: Path) -> bool:
    return os.path.lexists(path)  # a local stat: not blocking in any way that matters


@pytest.fixture
def port(tmp_path: Path) -> Path:
    return tmp_path / "p3dx"


@pytest.fixture
async def emu(port: Path) -> AsyncIterator[P3dxEmulator]:
    async with P3dxEmulator(SimRobot(), SimClock(rate=2.0), pty_path=port, watchdog_s=1.0) as e:
        yield e


@pytest.fixture
async def client(emu: P3dxEmulator, port: Path) -> AsyncIterator[RawPtyClient]:
    async with RawPtyClient(port) as c:
        yield c


async def test_the_pty_is_raw_behind_a_stable_symlink(emu: P3dxEmulator, port: Path) -> None:
    assert os.readlink(port) == emu.pty_device
    async with RawPtyClient(port) as c:
        c.write(bytes([0x0D, 0x0A, 0x03]))  # CR, LF, ^C: a cooked tty would mangle or act on them
        c.send(arcos.SYNC0)
        assert await c.packet() == arcos.encode(arcos.SYNC0)
    await emu.close()
    assert not _link_exists(port)


async def test_it_waits_in_sync_and_answers_the_handshake(client: RawPtyClient, emu: P3dxEmulator) -> None:
    assert await client.nothing_for(0.3)  # a robot in its wait state says nothing
    identity = await client.sync()
    assert identity == arcos.RobotIdentity("glassbot-sim", "Pioneer", "p3dx-sh")
    assert emu.firmware.state is State.READY


async def test_out_of_sequence_sync_gets_no_answer(client: RawPtyClient) -> None:
    client.send(arcos.SYNC2)
    assert await client.nothing_for(0.2)
    client.send(arcos.SYNC1)
    assert await client.nothing_for(0.2)
    assert (await client.sync()).subclass == "p3dx-sh"


async def test_motors_stay_disabled_until_enable(client: RawPtyClient, emu: P3dxEmulator) -> None:
    sip = await client.open_session(enable=False)
    assert not sip.motors_enabled
    client.send(Command.VEL, 300)
    for _ in range(3):
        sip = await client.sip()
    assert not sip.motors_enabled and sip.left_vel == sip.right_vel == 0 and not sip.moving
    client.send(Command.ENABLE, 1)
    client.send(Command.VEL, 300)
    while not (sip.moving and sip.left_vel >= 290):
        sip = await client.sip(within=2.0)
        client.send(Command.PULSE)  # keep the (1 sim-s) watchdog fed
    assert sip.motors_enabled and sip.moving
    assert emu.robot.cmd_v == pytest.approx(0.3)


async def test_sips_say_0x32_stopped_and_0x33_moving(client: RawPtyClient) -> None:
    await client.open_session()
    stopped = await client.packet(types=set(arcos.SIP_TYPES))
    assert stopped[3] == 0x32
    client.send(Command.RVEL, 30)
    rotvels: list[int] = []
    async with asyncio.timeout(5.0):
        while not rotvels or rotvels[-1] != 300:  # 30 °/s in 0.1 °/s units
            sip = arcos.parse_sip(await client.packet(types={0x33}))
            rotvels.append(sip.rotvel)
            client.send(Command.PULSE)
    # Accelerating at 100 °/s² (a SIP sampled within a millisecond of RVEL may still round to 0).
    assert any(0 < r < 300 for r in rotvels), rotvels
    assert sip.left_vel == -sip.right_vel != 0


async def test_odometry_counters_wrap_like_the_firmware(client: RawPtyClient, emu: P3dxEmulator) -> None:
    await client.open_session()
    emu.robot.reset_odometry(Pose2D(40.0, -40.0, math.radians(179.9)))
    sip = await client.fresh_sip()
    assert sip.xpos == 40000 & 0xFFFF  # the low 16 bits of a running count in mm (p3dx-sh)
    assert sip.ypos == -40000 & 0xFFFF
    assert -2048 <= sip.thpos <= 2047 and abs(sip.thpos) > 2040


async def test_seto_zeroes_the_counters(client: RawPtyClient, emu: P3dxEmulator) -> None:
    await client.open_session()
    emu.robot.reset_odometry(Pose2D(1.5, 2.5, 1.0))
    client.send(Command.SETO)
    sip = await client.fresh_sip()
    assert (sip.xpos, sip.ypos, sip.thpos) == (0, 0, 0)


async def test_the_watchdog_stops_a_silent_client_and_the_old_setpoint_returns(
    client: RawPtyClient, emu: P3dxEmulator
) -> None:
    """Pitfall 1: ARCOS stops after the watchdog and accelerates back to the old setpoint on any packet."""
    await client.open_session()
    client.send(Command.VEL, 200)
    await eventually(lambda: emu.firmware.watchdog_trips == 1, "the watchdog trips (1 sim-s at rate 2)")
    await eventually(lambda: not emu.robot.moving, "the robot stops")
    assert emu.robot.cmd_v == 0.0
    client.send(Command.PULSE)  # the robot wakes up...
    # ...and drives off again at the stale 200 mm/s
    await eventually(lambda: emu.robot.v > 0.19, "the old setpoint returns", tick=lambda: client.send(0))
    assert emu.firmware.watchdog_trips == 1


async def test_stop_brakes_and_e_stop_stops_at_once(client: RawPtyClient, emu: P3dxEmulator) -> None:
    await client.open_session()
    client.send(Command.VEL, 500)
    await eventually(lambda: emu.robot.v > 0.4, "the robot speeds up", tick=lambda: client.send(0))
    client.drain()  # SIPs of the speed-up, still queued (the first may predate the VEL)
    client.send(Command.STOP)
    speeds = []
    async with asyncio.timeout(5.0):
        while True:
            sip = await client.sip()
            client.send(Command.PULSE)
            speeds.append((sip.left_vel + sip.right_vel) / 2)
            if not sip.moving:
                break
    assert sum(1 for s in speeds if 0 < s < 400) >= 3, speeds  # braking at 0.6 m/s² takes several SIP cycles
    client.send(Command.VEL, 500)
    await eventually(lambda: emu.robot.v > 0.4, "the robot speeds up", tick=lambda: client.send(0))
    client.send(Command.E_STOP)
    await eventually(lambda: emu.firmware.commands[Command.E_STOP] == 1, "the robot reads E_STOP")
    assert not emu.robot.moving  # at once, not braking


async def test_vel2_drives_the_wheels(client: RawPtyClient, emu: P3dxEmulator) -> None:
    await client.open_session()
    client.send(Command.VEL2, arcos.vel2_arg(10, 10))  # both wheels 200 mm/s
    await eventually(lambda: emu.robot.v >= 0.2, "the robot reaches 0.2 m/s", tick=lambda: client.send(0))
    assert emu.robot.cmd_v == pytest.approx(0.2) and emu.robot.cmd_omega == 0.0


async def _config(client: RawPtyClient) -> arcos.ConfigPac:
    client.send(Command.CONFIG, 1)
    return arcos.parse_config(await client.packet(types={0x20}))


async def test_config_answers_a_configpac(client: RawPtyClient, emu: P3dxEmulator) -> None:
    await client.open_session()
    client.send(Command.SETV, 400)
    cfg = await _config(client)
    # A real-style serial: "SIM" would make ARIA take the robot for MobileSim and skip the laser.
    assert (cfg.robot_type, cfg.subtype, cfg.serial_number) == ("Pioneer", "p3dx-sh", "DX000001")
    assert (cfg.sip_cycle, cfg.watchdog, cfg.autobaud) == (100, 1000, 2)
    assert (cfg.trans_vel_top, cfg.trans_vel_max, cfg.trans_accel, cfg.trans_decel) == (1500, 400, 300, 600)
    assert cfg.firmware_version == "glassbot-emulator"


async def test_the_configpac_tops_bound_the_working_values(client: RawPtyClient, emu: P3dxEmulator) -> None:
    """ARIA clamps accel and decel to TransAccTop (and sends SETA to match): a top below the working
    decel made every ARIA client brake at the top's rate."""
    await client.open_session()
    cfg = await _config(client)
    assert (cfg.trans_vel_top, cfg.rot_vel_top, cfg.trans_acc_top, cfg.rot_acc_top) == (1500, 360, 2000, 300)
    assert cfg.trans_vel_max is not None and cfg.trans_vel_top >= cfg.trans_vel_max
    assert cfg.rot_vel_max is not None and cfg.rot_vel_top >= cfg.rot_vel_max
    assert cfg.trans_accel is not None and cfg.trans_decel is not None
    assert cfg.trans_acc_top >= max(cfg.trans_accel, cfg.trans_decel)
    assert cfg.rot_accel is not None and cfg.rot_decel is not None
    assert cfg.rot_acc_top >= max(cfg.rot_accel, cfg.rot_decel)
    # Above a top, ARCOS clamps to it; below, the working value is what was asked.
    for command, arg in ((Command.SETA, -5000), (Command.SETA, 800), (Command.SETV, 1200)):
        client.send(command, arg)
    client.send(Command.SETRA, 400)
    cfg = await _config(client)
    assert (cfg.trans_decel, cfg.trans_accel, cfg.trans_vel_max, cfg.rot_accel) == (2000, 800, 1200, 300)
    assert emu.robot.limits.decel == pytest.approx(2.0) and emu.robot.limits.max_v == pytest.approx(1.2)


async def test_the_serial_number_can_say_sim(port: Path) -> None:
    async with (
        P3dxEmulator(SimRobot(), SimClock(), pty_path=port, serial_number=SIMULATOR_SERIAL),
        RawPtyClient(port) as client,
    ):
        await client.open_session()
        assert (await _config(client)).serial_number == "SIM"


def test_limits_beyond_the_tops_are_refused() -> None:
    with pytest.raises(ValueError, match="decel 600 > 500"):
        P3dxEmulator(SimRobot(), SimClock(), tcp_port=0, tops=FlashTops(trans_acc_mm_s2=500))


async def test_sonar_readings_ride_on_the_sip(client: RawPtyClient) -> None:
    await client.open_session()
    discs: list[int] = []
    for _ in range(6):
        sip = await client.sip()
        assert sip.flags & 0x02  # sonar array 1 on
        discs += [n for n, _ in sip.sonars]
        assert all(rng == 5000 for _, rng in sip.sonars)  # no echo within range
    assert len(discs) >= 10  # one disc every 40 ms, in order, wrapping after 15
    assert all((b - a) % 16 == 1 for a, b in itertools.pairwise(discs))
    client.send(Command.SONAR, 0)
    assert (await client.fresh_sip()).sonars == ()


async def test_close_ends_the_session(client: RawPtyClient, emu: P3dxEmulator) -> None:
    await client.open_session()
    client.send(Command.CLOSE)
    await client.until_quiet()  # what was already on the line arrives, then the SIPs stop
    assert await client.nothing_for(0.3)
    assert emu.firmware.state is State.WAIT and not emu.firmware.motors_enabled


async def test_a_client_leaving_without_close_leaves_the_robot_open(port: Path, emu: P3dxEmulator) -> None:
    async with RawPtyClient(port) as first:
        await first.open_session()
    async with RawPtyClient(port) as second:
        second.send(arcos.SYNC0)  # = PULSE to an open robot: no echo, SIPs keep coming
        reply = await second.packet()
        assert reply[3] in arcos.SIP_TYPES
    assert emu.firmware.state is State.OPEN


async def test_the_stop_button_cuts_the_motors(client: RawPtyClient, emu: P3dxEmulator) -> None:
    await client.open_session()
    emu.firmware.press_stop_button()
    client.send(Command.ENABLE, 1)
    sip = await client.fresh_sip()
    assert not sip.motors_enabled and sip.estop_pressed


async def test_garbage_and_broken_packets_do_not_upset_it(client: RawPtyClient, emu: P3dxEmulator) -> None:
    client.write(os.urandom(2000).replace(b"\xfa", b"\x00"))
    client.write(arcos.encode(Command.VEL, 3)[:-1] + b"\x00")  # bad checksum
    client.write(arcos.frame(b"\x0b\x99\x01"))  # unknown argument type
    assert (await client.sync()).name == "glassbot-sim"
    assert emu.firmware.framer.bad_checksum >= 1 and emu.firmware.bad_commands == 1


async def test_a_collision_reports_stall_and_the_front_bumpers(port: Path) -> None:
    robot = SimRobot(collides=lambda pose: pose.x > 0.05)
    async with (
        P3dxEmulator(robot, SimClock(rate=2.0), pty_path=port) as emu,
        RawPtyClient(port) as client,
    ):
        await client.open_session()
        client.send(Command.VEL, 300)
        async with asyncio.timeout(5.0):
            sip = await client.sip()
            while not sip.stalled:
                sip = await client.sip()
        assert sip.left_stall and sip.right_stall
        assert sip.front_bumpers(5) == (True,) * 5 and not any(sip.rear_bumpers(5))
        assert emu.robot.collisions == 1


async def test_bumpers_pressed_and_wheels_held_by_hand_are_in_the_sip(
    client: RawPtyClient, emu: P3dxEmulator
) -> None:
    await client.open_session()
    emu.firmware.press_bumpers(front=0b00100, rear=0b10000)
    sip = await client.fresh_sip()
    assert sip.stall_bumpers == (0b00100 << 9) | (0b10000 << 1)  # bits 9-15 front, 1-7 rear
    assert sip.front_bumpers(5) == (False, False, True, False, False) and not sip.stalled
    emu.firmware.press_bumpers()
    emu.firmware.hold_wheels(left=False, right=True)
    sip = await client.fresh_sip()
    assert sip.stall_bumpers == 0x0100 and sip.right_stall and not sip.left_stall
    emu.firmware.hold_wheels(False, False)
    assert (await client.fresh_sip()).stall_bumpers == 0


async def test_a_wrong_line_rate_garbles_both_ways_and_hostbaud_switches(
    client: RawPtyClient, emu: P3dxEmulator
) -> None:
    client.set_baud(38400)  # the robot listens at 9600
    client.send(arcos.SYNC0)
    assert await client.nothing_for(0.2)
    client.set_baud(9600)
    await client.open_session()
    client.send(Command.HOSTBAUD, 2)
    await client.until_quiet()  # the last SIPs at 9600 (still on the line) arrive
    bad_before = client.framer.dropped + client.framer.garbage_bytes
    assert await client.nothing_for(0.3)  # the robot now talks at 38400: garbage at 9600
    assert client.framer.dropped + client.framer.garbage_bytes > bad_before
    client.set_baud(38400)
    assert (await client.sip()).motors_enabled
    assert emu.firmware.baud == 38400
    client.send(Command.CLOSE)  # CLOSE restores the FLASH rate
    await eventually(lambda: emu.firmware.baud == 9600, "CLOSE restores 9600 Bd", within=1.0)


@pytest.fixture
async def tcp_emu() -> AsyncIterator[P3dxEmulator]:
    async with P3dxEmulator(SimRobot(), SimClock(), tcp_port=0) as e:
        yield e


async def test_tcp_is_one_session_per_connection(tcp_emu: P3dxEmulator) -> None:
    async with RawTcpClient(*tcp_emu.tcp_address) as client:
        assert (await client.sync()).name == "glassbot-sim"
        client.send(Command.OPEN)
        await client.sip()
        assert tcp_emu.firmware.state is State.OPEN
    await eventually(lambda: tcp_emu.firmware.state is State.WAIT, "the session ends with the connection")


async def test_a_second_tcp_client_is_refused_while_the_first_drives(tcp_emu: P3dxEmulator) -> None:
    async with RawTcpClient(*tcp_emu.tcp_address) as driver:
        await driver.open_session()
        async with RawTcpClient(*tcp_emu.tcp_address) as intruder:
            async with asyncio.timeout(2.0):
                await intruder.eof.wait()  # refused: the line has one peer
            assert intruder.drain() == []  # and it heard nothing of the driver's session
        for _ in range(5):  # the intruder's end did not end the driver's session
            driver.send(Command.PULSE)
            await driver.sip()
        assert tcp_emu.firmware.state is State.OPEN and tcp_emu.tcp_refused == 1


async def test_a_client_idle_after_close_is_taken_over(tcp_emu: P3dxEmulator) -> None:
    """ARIA keeps its socket open after disconnect() (CLOSE): the next client must get the robot."""
    async with RawTcpClient(*tcp_emu.tcp_address) as idle:
        await idle.open_session()
        idle.send(Command.CLOSE)
        await eventually(lambda: tcp_emu.firmware.state is State.WAIT, "CLOSE ends the session")
        async with RawTcpClient(*tcp_emu.tcp_address) as newcomer:
            await newcomer.open_session()
            async with asyncio.timeout(2.0):
                await idle.eof.wait()  # the idle client was let go ...
            # ... having heard none of the newcomer's handshake, SIPs or CONFIGpac
            assert all(p[3] in arcos.SIP_TYPES for p in idle.drain())
            await idle.close()
            newcomer.send(Command.CONFIG, 1)
            assert arcos.parse_config(await newcomer.packet(types={0x20})).subtype == "p3dx-sh"
            for _ in range(5):  # the idle client's end did not end the newcomer's session
                newcomer.send(Command.PULSE)
                await newcomer.sip()
            assert tcp_emu.firmware.state is State.OPEN and tcp_emu.tcp_taken_over == 1


async def test_the_standalone_runner(tmp_path: Path) -> None:
    link = tmp_path / "manual"
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "glassbot.sim.p3dx_emulator",
        "--pty",
        str(link),
        "--log-level",
        "warning",
        stdout=asyncio.subprocess.PIPE,
    )
    try:
        assert proc.stdout is not None
        async with asyncio.timeout(20.0):
            banner = (await proc.stdout.readline()).decode()
        assert "P3-DX emulator" in banner and str(link) in banner
        async with RawPtyClient(link) as client:
            assert (await client.sync()).subclass == "p3dx-sh"
        proc.send_signal(signal.SIGINT)
        async with asyncio.timeout(10.0):
            assert await proc.wait() == 0
        assert not _link_exists(link)
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()


def test_a_stalled_host_finds_the_robot_stopped_by_its_watchdog_not_driven_all_the_while() -> None:
    # A paused simulator (SIGSTOP) catches up in one step when it resumes: the robot must have
    # stopped when its 2 s watchdog fell due, as the real one does, not driven on for the whole pause.
    robot = SimRobot()
    fw = P3dxFirmware(robot, watchdog_s=2.0)
    t = 0.0
    for cmd in (arcos.SYNC0, arcos.SYNC1, arcos.SYNC2, Command.OPEN):
        fw.receive(arcos.encode(cmd), t)
    fw.receive(arcos.encode(Command.ENABLE, 1), t)
    fw.receive(arcos.encode(Command.VEL, 200), t)
    for _ in range(10):  # 1 s of driving with a live client
        t += 0.1
        fw.receive(arcos.encode(Command.PULSE), t)
    assert robot.v == pytest.approx(0.2)
    x_then = robot.true_pose.x
    fw.poll(t + 10.0)  # the host wakes up 10 s later
    assert fw.watchdog_trips == 1
    # 2 s at 0.2 m/s, then braking at 0.6 m/s² (3.3 cm): not the 2 m of 10 s.
    assert robot.true_pose.x - x_then == pytest.approx(0.4 + 0.2**2 / (2 * 0.6), abs=0.01)
