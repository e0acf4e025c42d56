"""`glassbot sim`: serves both devices until SIGTERM, and draws pictures with --render."""

from __future__ import annotations

import asyncio
import contextlib
import os
import re
import signal
import sys
from asyncio.subprocess import PIPE
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from glassbot.cli import main
from glassbot.drivers.aria_p3dx import P3dx
from glassbot.drivers.sick_lms100 import Lms100
from tests.fakes.poll import eventually

LISTEN = re.compile(r"lidar at (?P<host>[\d.]+):(?P<port>\d+), base at (?P<base>\S+),")


async def test_sim_serves_both_devices_until_sigterm() -> None:
    argv = [
        "-m",
        "glassbot",
        "sim",
        "--world",
        "env1",
        "--lidar-port",
        "0",
        "--base-port",
        "0",
        "--rate",
        "2",
        "--lidar-settle",  # the client's default 25 Hz / 0.25° is a config change: it waits 0.5 s
        "0.5",
    ]
    proc = await asyncio.create_subprocess_exec(sys.executable, *argv, "--log-level", "warning", stdout=PIPE)
    try:
        assert proc.stdout is not None
        async with asyncio.timeout(30):
            line = (await proc.stdout.readline()).decode()
        m = LISTEN.search(line)
        assert m is not None, line
        assert "lidar settles 0.5 s after a config change" in line
        async with asyncio.timeout(30):
            async with Lms100(m["host"], int(m["port"])) as lidar:
                scan = await anext(aiter(lidar.scans()))
                assert len(scan.ranges) == 1081
                assert (scan.ranges > 0).sum() > 1000  # a closed room: echoes all round
            async with P3dx(m["base"]) as base:
                odo = await anext(aiter(base.odometry()))
                assert odo.battery_v > 10
        proc.send_signal(signal.SIGTERM)
        async with asyncio.timeout(15):
            rest = (await proc.stdout.read()).decode()
            assert await proc.wait() == 0
        assert "stopped: 0 collisions" in rest
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()


@contextlib.asynccontextmanager
async def glassbot(*argv: str, cwd: Path) -> AsyncIterator[asyncio.subprocess.Process]:
    """`glassbot ARGV` as a shell runs it (stdout piped, stderr to cwd/ARGV[0].log); SIGTERM, then
    kill, when the block ends."""
    env = {k: v for k, v in os.environ.items() if k != "GLASSBOT_CONFIG"}
    with (cwd / f"{argv[0]}.log").open("wb") as log:  # a file: a pipe nobody reads can fill up
        proc = await asyncio.create_subprocess_exec(
            sys.executable,
            "-m",
            "glassbot",
            *argv,
            "--log-level",
            "warning",
            stdout=PIPE,
            stderr=log,
            cwd=cwd,
            env=env,
        )
    try:
        yield proc
    finally:
        if proc.returncode is None:
            proc.send_signal(signal.SIGTERM)
            try:
                async with asyncio.timeout(15):
                    await proc.wait()
            except TimeoutError:
                proc.kill()
                await proc.wait()


@pytest.mark.timeout(150)
async def test_the_readmes_three_commands_drive_the_simulated_robot(tmp_path: Path) -> None:
    """README, "Without a robot": sim writes the daemon's config, the daemon uses it, goto drives."""
    conf = "out/sim.yaml"  # relative, as in the README: the commands share a working directory
    sim_argv = ["sim", "--world", "env1", "--lidar-port", "0", "--base-port", "0", "--daemon-config", conf]
    async with glassbot(*sim_argv, cwd=tmp_path) as sim:
        assert sim.stdout is not None
        async with asyncio.timeout(30):
            banner = [(await sim.stdout.readline()).decode() for _ in range(3)]
        assert any(f"glassbot daemon --config {conf}" in line for line in banner), banner
        async with glassbot("daemon", "--config", conf, cwd=tmp_path):
            sock = tmp_path / "out" / "sim" / "control.sock"
            await eventually(sock.exists, "the daemon listens on its control socket", within=60)
            # 1 m ahead of the start (the map frame's origin), in the open part of the room.
            async with glassbot("goto", "--config", conf, "1.0", "0.0", "--wait", cwd=tmp_path) as goto:
                async with asyncio.timeout(120):
                    out, _ = await goto.communicate()
            assert goto.returncode == 0, out.decode() + (tmp_path / "goto.log").read_text()
            assert "succeeded" in out.decode()
    assert (tmp_path / "out" / "sim" / "map.yaml").exists()  # the daemon's state, beside the config


def test_the_readmes_goto_is_env1s_destination_in_the_map_frame() -> None:
    from glassbot.sim.world import World

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    m = re.search(r"glassbot goto --config out/sim\.yaml (\S+) (\S+) --wait", readme)
    assert m is not None
    world = World.load("env1")
    goal = world.start.inverse().compose(world.goals["destination"])
    assert (float(m[1]), float(m[2])) == pytest.approx((goal.x, goal.y), abs=0.005)


def test_a_config_deep_in_a_tree_gets_a_control_socket_that_fits(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from glassbot.sim.runner import MAX_SOCKET_PATH, control_socket_in

    assert control_socket_in(tmp_path / "out" / "sim") == tmp_path / "out" / "sim" / "control.sock"
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    deep = tmp_path / ("d" * 60) / ("e" * 60) / "sim"
    sock = control_socket_in(deep)
    assert sock.parent == tmp_path and len(os.fsencode(sock)) <= MAX_SOCKET_PATH
    assert control_socket_in(deep) == sock  # the same config gives the same socket


def test_render_draws_world_drive_and_scan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "env2.png"
    assert main(["sim", "--world", "env2", "--render", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(out) in capsys.readouterr().out


def test_lidar_settle_takes_seconds_or_real(capsys: pytest.CaptureFixture[str]) -> None:
    from glassbot.cli import build_parser

    assert build_parser().parse_args(["sim", "--lidar-settle", "real"]).lidar_settle == 30.0
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(["sim", "--lidar-settle", "soon"])
    assert info.value.code == 2
    assert "expected seconds or 'real', got 'soon'" in capsys.readouterr().err


def test_unknown_world_and_drive_are_clear_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "--world", "atlantis"]) == 2
    assert "atlantis" in capsys.readouterr().err
    assert main(["sim", "--world", "env1", "--render", str(tmp_path / "x.png"), "--drive", "nope"]) == 2
    assert "has no drive 'nope'" in capsys.readouterr().err
