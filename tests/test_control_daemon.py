"""The daemon's control socket: its handlers, a second daemon on the same path, map saves across
PrivateTmp, and a bounded abuse run against a real daemon process driving the emulated robot."""

from __future__ import annotations

import asyncio
import contextlib
import errno
import os
import resource
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import msgspec
import pytest

from glassbot import planner
from glassbot.config import Config
from glassbot.control import INVALID_PARAMS, PARSE_ERROR, REFUSED, ControlServer
from glassbot.control_client import ControlClient, ControlError
from glassbot.daemon import Daemon, warm_up
from glassbot.demo import TERMINAL, daemon_config, run_mission
from glassbot.mapper.grid import CellClass
from glassbot.mapper.mapfile import load_layers, load_ros_map
from glassbot.sim.runner import Simulation, SimulationThread
from glassbot.sim.world import World
from tests.fakes.poll import eventually
from tests.test_daemon_e2e import MISSION_TIMEOUT_S, _devices_up, _drive_until_moving, eventually_async, rig
from tests.test_mission_cli import cli

pytestmark = pytest.mark.timeout(180)

READ_S = 10.0  # a bound on each wait, never a measured time
FD_LIMIT = 1024  # systemd's default soft LimitNOFILE, and the unit's
IDLE = 1100  # more idle clients than FD_LIMIT: what made `map save` time out before the cap


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm_up(Config())


def _unused_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _without_devices(run_dir: Path) -> Config:
    """A daemon whose laser and base never answer: it serves the control socket all the same."""
    cfg = Config()
    r = msgspec.structs.replace
    return r(
        cfg,
        lidar=r(cfg.lidar, host="127.0.0.1", port=_unused_port()),
        base=r(cfg.base, port=f"tcp://127.0.0.1:{_unused_port()}"),
        daemon=r(cfg.daemon, socket_path=str(run_dir / "control.sock"), state_dir=str(run_dir)),
    )


def _daemon_command(cfg: Config, run_dir: Path) -> list[str]:
    run_dir.mkdir(parents=True, exist_ok=True)
    config_file = run_dir / "glassbot.yaml"
    config_file.write_text(msgspec.yaml.encode(cfg).decode())
    return [sys.executable, "-m", "glassbot", "daemon", "--config", str(config_file)]


@contextlib.asynccontextmanager
async def daemon_process(
    cfg: Config, run_dir: Path, wrap: list[str] | None = None
) -> AsyncIterator[subprocess.Popen[bytes]]:
    """`glassbot daemon` as systemd runs it, in its own process; yields once its socket answers."""
    cmd = [*(wrap or []), *_daemon_command(cfg, run_dir), "--log-json"]
    log_path = run_dir / "daemon.log"
    with log_path.open("wb") as log_file:
        proc = subprocess.Popen(cmd, stdout=log_file, stderr=subprocess.STDOUT)  # noqa: ASYNC220
    sock = Path(cfg.daemon.socket_path or "")

    async def answers() -> bool:
        assert proc.poll() is None, log_path.read_text()[-3000:]
        with contextlib.suppress(ControlError):
            async with ControlClient(sock) as client:
                await client.call("status")
                return True
        return False

    try:
        await eventually_async(answers, "the daemon answers on its socket", within=60)
        yield proc
    finally:
        proc.terminate()
        try:
            await asyncio.to_thread(proc.wait, 20)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise


# ---- the handlers ----------------------------------------------------------------------------------


async def _raw_call(path: Path, line: bytes) -> dict[str, Any]:
    reader, writer = await asyncio.open_unix_connection(str(path))
    try:
        writer.write(line + b"\n")
        await writer.drain()
        reply = await asyncio.wait_for(reader.readline(), READ_S)
    finally:
        writer.close()
    assert reply, "no reply"
    result: dict[str, Any] = msgspec.json.decode(reply)
    return result


async def test_absurd_numbers_and_nul_paths_are_invalid_params(tmp_path: Path) -> None:
    daemon = Daemon(Config(), socket_path=tmp_path / "control.sock", state_dir=tmp_path)
    await daemon.control.start()
    try:
        huge = "9" * 400  # an integer JSON allows; as a float it overflows
        for params in (f'{{"x": {huge}, "y": 1}}', f'{{"x": 0, "y": -{huge}}}'):
            line = f'{{"id": 1, "method": "mission.start", "params": {params}}}'
            reply = await _raw_call(daemon.control.path, line.encode())
            assert reply["error"]["code"] == INVALID_PARAMS, reply
        assert daemon.mission is None
        nul = msgspec.json.encode(
            {"id": 2, "method": "map.save", "params": {"path": str(tmp_path / "fl\0or")}}
        )
        reply = await _raw_call(daemon.control.path, nul)
        assert reply["error"]["code"] == INVALID_PARAMS, reply
        assert "NUL" in reply["error"]["message"]
        async with ControlClient(daemon.control.path) as client:  # the daemon-side save still works
            written = (await client.call("map.save", path=str(tmp_path / "floor")))["written"]
            assert {Path(p).name for p in written} == {"floor.yaml", "floor.pgm", "floor.npz"}
            with pytest.raises(ControlError) as no_mission:
                await client.call("mission.abort")
            assert -32099 <= (no_mission.value.code or 0) <= -32000
    finally:
        await daemon.control.close()


async def test_a_refused_goto_leaves_the_running_mission_driving(tmp_path: Path) -> None:
    async with rig(tmp_path) as r:
        follow = asyncio.create_task(run_mission(r.daemon, r.goal(), MISSION_TIMEOUT_S + 30))
        await _drive_until_moving(r)
        assert r.daemon.mission is not None
        running = r.daemon.mission.id
        wall = r.sim.world_to_odometry(r.sim.world.start.x, 0.0)

        def wall_mapped() -> bool:
            """The daemon's planner refuses the goal in the south wall now, and the wall has been an
            obstacle long enough to be refused at once (not waited for: glassbot/replanning.py)."""
            latest = r.daemon.poses.latest()
            assert latest is not None
            d = r.daemon
            try:
                planner.plan(
                    d.classes,
                    (latest[1].x, latest[1].y),
                    wall,
                    grid=d.grid,
                    config=d.cfg.planner,
                    robot=d.cfg.robot,
                )
            except planner.GoalBlocked as err:
                return d.obstacle_age.established(
                    err.blockers, time.monotonic(), d.cfg.daemon.established_obstacle_s
                )
            except planner.PlanError:
                pass
            return False

        async with ControlClient(r.daemon.control.path) as client:
            with pytest.raises(ControlError, match="outside_map") as outside:
                await client.call("mission.start", x=1000.0, y=0.0)
            assert outside.value.code == REFUSED
            await eventually(wall_mapped, "the south wall is mapped", within=30.0)
            with pytest.raises(ControlError, match="goal_blocked"):
                await client.call("mission.start", x=wall[0], y=wall[1])
            status = await client.call("status")
        assert status["mission"]["id"] == running
        assert status["mission"]["state"] in ("planning", "driving")
        # It drives on: forward again after the refusals (not a replacement's zero).
        await eventually(lambda: r.sim.robot.cmd_v > 0.0, "driving", within=10.0)
        assert r.daemon.mission.id == running and r.daemon.mission.state.active
        follow.cancel()


# ---- one daemon per socket -------------------------------------------------------------------------


async def test_a_second_daemon_on_the_same_socket_exits_2_and_touches_nothing(tmp_path: Path) -> None:
    async def status(params: dict[str, Any]) -> dict[str, Any]:
        return {"state": "idle"}

    first = ControlServer(tmp_path / "control.sock", {"status": status})  # the running daemon's socket
    await first.start()
    try:
        inode = os.stat(first.path).st_ino
        command = _daemon_command(_without_devices(tmp_path), tmp_path)
        second = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # noqa: ASYNC220
        try:

            def ended_or_took_over() -> bool:
                return second.poll() is not None or os.stat(first.path).st_ino != inode

            await eventually(ended_or_took_over, "the second daemon ends", within=60)
        finally:
            if second.poll() is None:
                second.kill()
            _, err = await asyncio.to_thread(second.communicate)
        assert second.returncode == 2, err.decode()
        assert "already" in err.decode() or "another glassbot daemon" in err.decode()
        assert os.stat(first.path).st_ino == inode
        assert not (tmp_path / "map.yaml").exists()  # nor was an empty map saved over the first's
        async with ControlClient(first.path) as client:
            assert await client.call("status") == {"state": "idle"}
    finally:
        await first.close()


# ---- map save lands where the operator asked ---------------------------------------------------


def _private_mounts_work(probe_dir: Path) -> bool:
    if shutil.which("unshare") is None:
        return False
    probe_dir.mkdir(parents=True, exist_ok=True)
    cmd = ["unshare", "-Urm", "sh", "-c", 'mount -t tmpfs tmpfs "$0"', str(probe_dir)]
    return subprocess.run(cmd, capture_output=True, check=False).returncode == 0


async def test_map_save_writes_on_the_operators_side_of_private_tmp(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """PrivateTmp=yes in miniature: the daemon sees an empty tmpfs where the operator's directory is."""
    private = tmp_path / "tmp"
    if not _private_mounts_work(private):
        pytest.skip("no unprivileged mount namespaces here (unshare -Urm)")
    hide = ["unshare", "-Urm", "sh", "-c", 'mount -t tmpfs tmpfs "$0" && exec "$@"', str(private)]
    cfg = _without_devices(tmp_path / "run")
    async with daemon_process(cfg, tmp_path / "run", wrap=hide):
        capsys.readouterr()
        assert await cli("map", "save", str(private / "floor"), "--socket", str(cfg.daemon.socket_path)) == 0
        written = capsys.readouterr().out.split()
    assert sorted(Path(p).name for p in written) == ["floor.npz", "floor.pgm", "floor.yaml"]
    classes, grid = load_ros_map(private / "floor.yaml")
    assert classes.shape == grid.shape == (grid.height, grid.width)
    assert (classes == CellClass.UNKNOWN).all()  # nothing mapped: the devices never answered
    _, layers = load_layers(private / "floor.npz")
    assert {"wdc", "sdc", "near_hits"} <= set(layers)


# ---- abuse ---------------------------------------------------------------------------------------


def _rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


@contextlib.contextmanager
def _descriptors(n: int) -> Iterator[None]:
    """At least `n` more file descriptors for this process (the 1000 clients)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    need = len(os.listdir("/proc/self/fd")) + n
    if soft != resource.RLIM_INFINITY and soft < need:
        if hard != resource.RLIM_INFINITY and hard < need:
            pytest.skip(f"RLIMIT_NOFILE hard limit {hard} < {need}")
        resource.setrlimit(resource.RLIMIT_NOFILE, (need, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))


def _connect_idle(path: Path, n: int) -> list[socket.socket]:
    """`n` connections that never send anything (each connect bounded: a daemon out of
    descriptors stops accepting, and a full backlog would block forever)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            socks.append(s)
            s.setblocking(False)
            deadline = time.monotonic() + READ_S
            while (err := s.connect_ex(str(path))) == errno.EAGAIN:  # a full backlog: wait for accept()
                assert time.monotonic() < deadline, "the daemon stopped accepting connections"
                time.sleep(0.001)
            assert err == 0, os.strerror(err)
    except BaseException:
        for s in socks:
            s.close()
        raise
    return socks


def _send_10mb_line(path: Path) -> bytes:
    """Ten megabytes without a newline; returns what the daemon answered before it hung up."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(READ_S)
        s.connect(str(path))
        chunk = b"x" * 65536
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            for _ in range(160):
                s.sendall(chunk)
        reply = b""
        with contextlib.suppress(ConnectionResetError):
            while b"\n" not in reply and (data := s.recv(4096)):
                reply += data
        return reply


async def _mission(sock: Path, goal: tuple[float, float]) -> dict[str, Any]:
    async with asyncio.timeout(60), ControlClient(sock) as client:
        started = await client.call("mission.start", x=goal[0], y=goal[1])
        async for event in client.events():
            mission = event["params"].get("mission") or {}
            if mission.get("id") == started["id"] and mission.get("state") in TERMINAL:
                return mission
    raise AssertionError("unreachable")


async def test_abuse_leaves_a_daemon_that_drives(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """1100 idle connections, a 10 MB line, deep nesting, a subscriber that never reads: the daemon
    answers a stop throughout, then drives a mission, and grew by under 20 MB."""
    sim = Simulation(World.load("env1"), base_pty=tmp_path / "p3dx")
    async with SimulationThread(sim) as eps:
        cfg = daemon_config(Config(), eps, tmp_path, MISSION_TIMEOUT_S)
        # A small send buffer: the subscriber below is dropped within seconds, not minutes.
        cfg = msgspec.structs.replace(
            cfg, daemon=msgspec.structs.replace(cfg.daemon, control_send_buffer_bytes=4096)
        )
        sock = Path(cfg.daemon.socket_path or "")
        as_systemd_does = ["sh", "-c", f'ulimit -S -n {FD_LIMIT} && exec "$0" "$@"']
        async with daemon_process(cfg, tmp_path, wrap=as_systemd_does) as proc:
            await eventually_async(lambda: _devices_up(sock), "both devices up", within=60)
            before = _rss_kb(proc.pid)

            with _descriptors(IDLE + 100):
                idle = await asyncio.to_thread(_connect_idle, sock, IDLE)
                try:
                    capsys.readouterr()
                    assert await cli("stop", "--socket", str(sock)) == 0  # `glassbot stop` gets through
                    assert "no mission is running" in capsys.readouterr().out
                    assert (
                        await cli("map", "save", str(tmp_path / "held" / "floor"), "--socket", str(sock)) == 0
                    )
                finally:
                    for s in idle:
                        s.close()

            reply = await asyncio.to_thread(_send_10mb_line, sock)
            assert b"longer than" in reply, reply[:200]

            deep = b'{"id": 1, "method": "status", "params": ' + b"[" * 1000 + b"]" * 1000 + b"}"
            assert (await _raw_call(sock, deep))["error"]["code"] == PARSE_ERROR

            stuck = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                stuck.connect(str(sock))
                stuck.sendall(b'{"jsonrpc": "2.0", "id": 1, "method": "subscribe"}\n')  # and never reads

                async def dropped() -> bool:
                    async with ControlClient(sock) as client:
                        return bool((await client.call("status"))["control"]["slow_dropped"] >= 1)

                await eventually_async(dropped, "the stuck subscriber is dropped", within=60)
            finally:
                stuck.close()

            ahead = sim.world_to_odometry(sim.world.start.x + 1.0, sim.world.start.y)
            mission = await _mission(sock, ahead)
            assert mission["state"] == "succeeded", mission
            after = _rss_kb(proc.pid)
            async with ControlClient(sock) as client:
                counters = (await client.call("status"))["control"]
        assert proc.returncode == 0
    assert after - before < 20 * 1024, (before, after)
    assert counters["evicted"] >= IDLE - counters["max_connections"]
    assert counters["accept_errors"] == 0  # the cap keeps it below LimitNOFILE
    assert (tmp_path / "daemon.log").stat().st_size < 1_000_000  # the journal is not flooded
    assert sim.collisions == 0
