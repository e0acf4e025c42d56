"""`glassbot base info|drive` as a user runs them, in a subprocess, against the emulator."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import sys
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from glassbot.drivers.arcos import Command
from glassbot.sim.clock import SimClock
from glassbot.sim.p3dx_emulator import P3dxEmulator, State
from glassbot.sim.robot import SimRobot
from tests.fakes.poll import eventually


@pytest.fixture
def port(tmp_path: Path) -> Path:
    return tmp_path / "p3dx"


@pytest.fixture
async def emu(port: Path) -> AsyncIterator[P3dxEmulator]:
    async with P3dxEmulator(SimRobot(), SimClock(), pty_path=port) as e:
        yield e


async def _glassbot(*args: str, sigint_ignored: bool = False) -> asyncio.subprocess.Process:
    env = {k: v for k, v in os.environ.items() if k != "GLASSBOT_CONFIG"}  # not the shell's config
    return await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "glassbot",
        *args,
        "--log-level",
        "warning",
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE,
        env=env,
        # As a background job of a script starts it: SIGINT ignored, inherited across exec.
        preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if sigint_ignored else None,
    )


async def _run(*args: str) -> tuple[int, str, str]:
    proc = await _glassbot(*args)
    async with asyncio.timeout(30.0):
        out, err = await proc.communicate()
    assert proc.returncode is not None
    return proc.returncode, out.decode(), err.decode()


async def test_info_prints_identity_config_battery_and_odometry(emu: P3dxEmulator, port: Path) -> None:
    code, out, err = await _run("base", "info", "--port", str(port))
    assert code == 0, err
    assert "glassbot-sim (Pioneer p3dx-sh)" in out and "firmware glassbot-emulator" in out
    assert "battery   13.0 V" in out and "watchdog 2000 ms" in out
    assert "motors    disabled" in out  # info does not power the motors
    assert "odometry  x 0.000 m" in out
    assert emu.firmware.state is State.WAIT  # and it closed the robot behind it

    code, out, _ = await _run("base", "info", "--port", str(port), "--json")
    info = json.loads(out)
    assert code == 0 and info["subclass"] == "p3dx-sh" and info["config"]["sip_cycle"] == 100
    assert info["odometry"]["battery_v"] == 13.0 and info["limits"]["max_v_m_s"] == 0.5


async def test_drive_drives_then_stops(emu: P3dxEmulator, port: Path) -> None:
    x0 = emu.robot.true_pose.x
    code, out, err = await _run("base", "drive", "--port", str(port), "--v", "0.2", "--seconds", "1")
    assert code == 0, err
    assert "driving v 0.200 m/s" in out and "stopped" in out
    assert emu.robot.cmd_v == 0.0 and emu.firmware.state is State.WAIT
    assert emu.robot.true_pose.x - x0 > 0.05


async def test_drive_clamps_to_the_configured_limit(emu: P3dxEmulator, port: Path) -> None:
    code, out, err = await _run("base", "drive", "--port", str(port), "--v", "3", "--seconds", "0.3")
    assert code == 0, err
    assert "driving v 0.500 m/s" in out and "(clamped: v 3 > 0.5 m/s)" in out


async def test_drive_rounding_to_the_robots_units_is_not_a_clamp(emu: P3dxEmulator, port: Path) -> None:
    code, out, err = await _run(
        "base", "drive", "--port", str(port), "--v", "0.1234", "--omega", "0.1", "--seconds", "0.2"
    )
    assert code == 0, err
    assert "driving v 0.123 m/s, ω 0.105 rad/s" in out  # 1 mm/s and 1 °/s steps
    assert "clamped" not in out


async def test_drive_reports_the_final_pose_once_the_robot_stands(emu: P3dxEmulator, port: Path) -> None:
    # At 0.5 m/s the robot brakes (0.6 m/s²) for about 0.2 m after STOP.
    code, out, err = await _run("base", "drive", "--port", str(port), "--v", "0.5", "--seconds", "1.5")
    assert code == 0, err
    final = next(line for line in out.splitlines() if line.startswith("final"))
    assert "still moving" not in final
    x = float(final.split()[2])
    assert not emu.robot.moving
    assert x == pytest.approx(emu.robot.odom_pose.x, abs=0.005)


@pytest.mark.parametrize(
    ("signum", "sigint_ignored"),
    [(signal.SIGINT, False), (signal.SIGINT, True), (signal.SIGTERM, False)],
    ids=["ctrl-c", "ctrl-c-started-with-sigint-ignored", "sigterm"],
)
async def test_ctrl_c_or_sigterm_stops_the_robot_at_once(
    emu: P3dxEmulator, port: Path, signum: signal.Signals, sigint_ignored: bool
) -> None:
    proc = await _glassbot(
        "base", "drive", "--port", str(port), "--v", "0.3", "--seconds", "60", sigint_ignored=sigint_ignored
    )
    try:
        await eventually(lambda: emu.robot.v > 0.1, "the robot drives", within=20.0)
        proc.send_signal(signum)
        async with asyncio.timeout(10.0):
            out, _ = await proc.communicate()
        assert proc.returncode == 128 + signum
        assert "stopped" in out.decode()
        assert emu.robot.cmd_v == 0.0  # STOP, not the firmware watchdog
        assert emu.firmware.watchdog_trips == 0 and emu.firmware.commands[Command.STOP] >= 2
        assert emu.firmware.state is State.WAIT
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()


async def test_no_robot_is_exit_1_with_the_reason(tmp_path: Path) -> None:
    code, _, err = await _run("base", "info", "--port", str(tmp_path / "missing"))
    assert code == 1 and "cannot open" in err
