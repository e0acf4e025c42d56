"""`glassbot goto/status/stop/map save` against a running daemon (itself against both emulators)."""

from __future__ import annotations

import asyncio
import json
import math
import socket
from pathlib import Path

import pytest

from glassbot.cli import main
from glassbot.config import Config
from glassbot.daemon import warm_up
from glassbot.mapper.grid import CellClass
from glassbot.mapper.mapfile import load_layers, load_ros_map
from glassbot.types import Pose2D
from tests.fakes.poll import eventually
from tests.test_daemon_e2e import rig

pytestmark = pytest.mark.timeout(120)


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm_up(Config())


async def cli(*argv: str) -> int:
    """The CLI in a thread: it runs its own event loop, as from a shell."""
    return await asyncio.to_thread(main, list(argv))


def ended_levels(err: str) -> list[str]:
    """The levels of the daemon's "mission ended" lines among the JSON log lines ("<priority>{…}")
    that the CLI's log setup sends to stderr."""
    lines = (line.partition(">")[2] for line in err.splitlines() if line.startswith("<"))
    return [doc["level"] for doc in map(json.loads, lines) if doc.get("event") == "mission ended"]


async def test_status_goto_stop_and_map_save(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    async with rig(tmp_path) as r:
        sock = str(r.daemon.control.path)
        await eventually(
            lambda: r.daemon.lidar.connected and r.daemon.base.connected, "devices up", within=30
        )
        capsys.readouterr()
        assert await cli("status", "--json", "--socket", sock) == 0
        status = json.loads(capsys.readouterr().out)
        assert status["state"] == "idle"
        assert status["lidar"]["connected"] and status["base"]["connected"]

        gx, gy = r.goal()
        assert await cli("goto", str(gx), str(gy), "--socket", sock) == 0
        assert "started" in capsys.readouterr().out
        await eventually(lambda: r.sim.robot.v > 0.05, "the robot drives", within=30)
        assert await cli("status", "--socket", sock) == 0
        human = capsys.readouterr().out
        assert human.startswith(("driving", "planning"))
        assert "lidar     connected" in human

        assert await cli("stop", "--socket", sock) == 0
        captured = capsys.readouterr()
        assert "aborted; the robot is stopped" in captured.out
        assert ended_levels(captured.err) == ["info"]  # an operator's abort is no error
        await eventually(lambda: r.sim.robot.cmd_v == 0.0, "zero commanded", within=1.0)

        # The CLI writes the files itself: a relative path is the operator's, as in a shell.
        (tmp_path / "operator").mkdir()
        monkeypatch.chdir(tmp_path / "operator")
        assert await cli("map", "save", "floor", "--socket", sock) == 0
        assert capsys.readouterr().out.split() == ["floor.yaml", "floor.pgm", "floor.npz"]
        classes, grid = load_ros_map(tmp_path / "operator" / "floor.yaml")
        assert grid == r.daemon.grid
        assert (classes == CellClass.FREE).sum() > 100  # the room it drove in
        _, layers = load_layers(tmp_path / "operator" / "floor.npz")
        assert layers["seen"].max() > 0


async def test_goto_wait_reports_failure_with_the_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    async with rig(tmp_path, plan_retry_s=2.0) as r:
        sock = str(r.daemon.control.path)
        await eventually(
            lambda: r.daemon.lidar.connected and r.daemon.base.connected, "devices up", within=30
        )
        start = r.sim.world.start
        x, y = r.sim.world_to_odometry(start.x, 0.0)  # in the south wall: blocked as soon as it is seen
        code = await cli("goto", str(x), str(y), "--wait", "--socket", sock)
        captured = capsys.readouterr()
        assert code == 1
        assert "failed: goal_blocked" in captured.err
        assert ended_levels(captured.err) == ["error"]
        assert "left" in captured.out  # the progress lines


async def test_goto_a_named_goal_and_set_the_pose(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    goals = tmp_path / "goals.yaml"
    goals.write_text("desk: {x: 1.0, y: 0.1, theta_deg: 90}\ndoor: {x: 2.5, y: 0.5}\n")  # map frame
    async with rig(tmp_path, goals_file=str(goals)) as r:
        sock = str(r.daemon.control.path)
        await eventually(lambda: r.daemon.pose() is not None, "odometry", within=30)
        capsys.readouterr()
        assert await cli("goto", "--goal", "kitchen", "--socket", sock) == 1
        assert "no goal 'kitchen'; it has: desk, door" in capsys.readouterr().err
        assert await cli("goto", "1", "--socket", sock) == 2  # X without Y
        assert await cli("goto", "1", "2", "--goal", "door", "--socket", sock) == 2
        assert "goto takes X Y or --goal NAME" in capsys.readouterr().err

        assert await cli("goto", "--goal", "desk", "--wait", "--socket", sock) == 0
        out = capsys.readouterr().out
        assert "to (1, 0.1) (desk) started" in out and "succeeded" in out
        desk = r.sim.world.start.compose(Pose2D(1.0, 0.1))
        assert r.sim.robot.true_pose.distance_to(desk) < 0.3
        await eventually(lambda: r.sim.robot.v == 0.0 and r.sim.robot.omega == 0.0, "it stands", within=5)

        # Where the robot stands, roughly: the daemon searches around it and settles on the map's pose.
        here = r.daemon.pose()
        assert here is not None
        rough = (here.x + 0.1, here.y - 0.05, math.degrees(here.theta) + 4.0)
        assert await cli("pose", "set", *(f"{v:.3f}" for v in rough), "--socket", sock) == 0
        assert "searches around it: relocalizing" in capsys.readouterr().out
        await eventually(
            lambda: r.daemon.localizer.state == "tracking" and r.daemon.localizer.matched,
            "a scan matches the map",
            within=10,
        )
        pose = r.daemon.pose()
        assert pose is not None and pose.distance_to(here) < 0.03  # it has not moved since
        assert await cli("status", "--socket", sock) == 0
        assert "localization tracking, matched" in capsys.readouterr().out


async def test_no_daemon_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert await cli("status", "--socket", str(tmp_path / "nobody.sock")) == 1
    assert "no glassbot daemon at" in capsys.readouterr().err


async def test_a_stop_that_gets_no_answer_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    deaf = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)  # connects, never answers
    deaf.bind(str(tmp_path / "deaf.sock"))
    deaf.listen(1)
    try:
        assert await cli("stop", "--socket", str(tmp_path / "deaf.sock")) == 1
    finally:
        deaf.close()
    assert "did not answer" in capsys.readouterr().err
