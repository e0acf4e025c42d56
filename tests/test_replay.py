"""See it live, record it, replay it: a real `glassbot demo --foxglove --record` watched by a client
speaking Foxglove's protocol, its recording read back, replayed into the very map it saved; a recording
cut by SIGKILL; a ROS 2 bag written here and mapped by ours."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import time
from asyncio.subprocess import PIPE
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from glassbot import cli
from glassbot.config import Config
from glassbot.daemon import warm_up
from glassbot.mapper import load_map
from glassbot.viz import topics
from tests.fakes.foxglove_client import SUBPROTOCOLS, FoxgloveClient, laser_scan
from tests.fakes.poll import eventually

pytest.importorskip("foxglove")
replay = pytest.importorskip("glassbot.replay")

pytestmark = pytest.mark.timeout(300)

DEMO_TIMEOUT_S = 240.0
MISSION_TIMEOUT_S = 120.0
# A mission along 10 m of glass that the robot completes: a long, full recording (env1's goal behind
# its pane may be refused early, which leaves little to score).
WORLD = "glass_corridor"
FOXGLOVE_TOPICS = {
    topics.SCAN: "foxglove.LaserScan",
    topics.MAP: "foxglove.Grid",
    topics.GLASS: "foxglove.SceneUpdate",
    topics.PATH: "foxglove.PosesInFrame",
    topics.POSE: "foxglove.PoseInFrame",
    topics.TF: "foxglove.FrameTransforms",
    topics.LOG: "foxglove.Log",
}
GLASSBOT_TOPICS = {
    topics.ODOM: "glassbot.Odometry",
    topics.STATUS: "glassbot.Status",
    topics.RAW_LIDAR: "glassbot.RawBytes",
    topics.RAW_BASE: "glassbot.RawBytes",
    topics.SESSION: "glassbot.DeviceSession",
    topics.STEP: "glassbot.MapStep",
}


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm_up(Config())  # compile the kernels once, outside any event loop


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def demo_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "glassbot", "demo", *args]


def demo_env(tmp: Path) -> dict[str, str]:
    # The demo's run directory (pty, socket) goes under the test's directory, even after a SIGKILL.
    return {**os.environ, "TMPDIR": str(tmp)}


@dataclass
class DemoRun:
    proc: subprocess.Popen[str]
    port: int
    recording: Path
    out: Path
    stderr: Path
    _summary: dict[str, Any] | None = None

    def finish(self) -> dict[str, Any]:
        """The demo's JSON summary, once it has ended (it runs the mission to its end)."""
        if self._summary is None:
            stdout, _ = self.proc.communicate(timeout=DEMO_TIMEOUT_S)
            # 1: the mission failed (the planner's business, not this file's); it is recorded all the same.
            assert self.proc.returncode in (0, 1), (stdout, self.stderr.read_text()[-3000:])
            self._summary = json.loads(stdout.strip().splitlines()[-1])
        return self._summary


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DemoRun]:
    tmp = tmp_path_factory.mktemp("demo")
    port = free_port()
    rec, out, err = tmp / "run.mcap", tmp / "out", tmp / "stderr.log"
    args = ["--world", WORLD, "--foxglove", str(port), "--record", str(rec), "--out", str(out), "--json"]
    # A mission that fails ends well within the wait for the demo (the default timeout is 300 s).
    args += ["--timeout", str(MISSION_TIMEOUT_S)]
    args += ["--log-level", "info"]
    with err.open("w") as stderr:
        proc = subprocess.Popen(
            demo_command(*args), stdout=subprocess.PIPE, stderr=stderr, text=True, env=demo_env(tmp)
        )
    run = DemoRun(proc, port, rec, out, err)
    try:
        yield run
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


async def connect(port: int, within: float = 60.0) -> FoxgloveClient:
    """The demo compiles and starts the simulator before its server listens."""
    deadline = time.monotonic() + within
    while True:
        try:
            return await FoxgloveClient.connect("127.0.0.1", port)
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)


async def test_a_viewer_sees_the_channels_and_decodes_a_laser_scan(demo: DemoRun) -> None:
    client = await connect(demo.port)
    try:
        assert client.protocol in SUBPROTOCOLS
        async with asyncio.timeout(60):
            channels = await client.wait_for_topics(set(FOXGLOVE_TOPICS) | set(GLASSBOT_TOPICS))
        for topic, schema in {**FOXGLOVE_TOPICS, **GLASSBOT_TOPICS}.items():
            assert channels[topic].schema_name == schema, topic
        assert channels[topics.SCAN].encoding == "protobuf"
        assert channels[topics.STATUS].encoding == "json"
        sub = await client.subscribe(channels[topics.SCAN])
        async with asyncio.timeout(30):
            stamp_ns, payload = await client.message(sub)
    finally:
        await client.close()
    scan = laser_scan(payload)
    assert scan["frame_id"] == topics.LASER_FRAME
    assert len(scan["ranges"]) == 1081 and len(scan["intensities"]) == 1081
    assert scan["start_angle"] == pytest.approx(-0.75 * np.pi) and scan["end_angle"] == pytest.approx(
        0.75 * np.pi
    )
    echoes = scan["ranges"][np.isfinite(scan["ranges"])]
    assert echoes.size > 500 and echoes.min() > 0.0 and echoes.max() < 20.0  # the room, from inside
    assert abs(stamp_ns / 1e9 - time.time()) < 60.0  # a viewer's clock: wall time


def test_the_recording_reads_back_with_every_channel(demo: DemoRun) -> None:
    from mcap.reader import make_reader

    summary = demo.finish()
    assert summary["recording"] == [str(demo.recording)]
    seconds = summary["duration_s"]
    with demo.recording.open("rb") as f:
        reader = make_reader(f)
        s = reader.get_summary()
        assert s is not None and s.statistics is not None
        by_topic = {ch.topic: ch for ch in s.channels.values()}
        counts = {s.channels[c].topic: n for c, n in s.statistics.channel_message_counts.items()}
        for topic, schema in {**FOXGLOVE_TOPICS, **GLASSBOT_TOPICS}.items():
            assert s.schemas[by_topic[topic].schema_id].name == schema, topic
        logs = [m.data for _, ch, m in reader.iter_messages(topics=[topics.LOG])]
    steps = counts[topics.STEP]
    assert steps > 20 * seconds  # 25 scans a second for the length of the mission
    assert counts[topics.SCAN] >= steps / 4  # at most every viz.scan_period_s (0.1 s) of 0.04 s
    assert counts[topics.SESSION] == 2  # one laser and one base connection
    assert counts[topics.RAW_LIDAR] > 0 and counts[topics.RAW_BASE] > 0
    assert counts[topics.ODOM] == counts[topics.POSE] == counts[topics.TF] > 8 * seconds  # 10 Hz SIPs
    assert counts[topics.MAP] >= seconds / 2  # every map_period_s (1 s)
    assert any(b"mission ended" in m for m in logs)


def test_replaying_the_demo_with_its_config_rebuilds_its_map_exactly(
    demo: DemoRun, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demo.finish()
    assert cli.main(["replay", str(demo.recording), "--out", str(tmp_path), "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["source"] == "glassbot"
    assert result["mismatches"] == result["steps_unmatched"] == result["odometry_unmatched"] == 0
    saved, replayed = load_map(demo.out / "map"), load_map(tmp_path / "map")
    assert saved.grid == replayed.grid
    assert np.array_equal(saved.classes, replayed.classes)  # the ROS map
    assert saved.layers.keys() == replayed.layers.keys()
    for name, layer in saved.layers.items():  # every counter of the .npz
        assert np.array_equal(layer, replayed.layers[name]), name


def test_a_replay_is_deterministic(demo: DemoRun) -> None:
    demo.finish()
    files = replay.recording_files([demo.recording])
    cfg = replay.recorded_config(files)
    assert cfg is not None
    a, b = replay.replay(files, cfg), replay.replay(files, cfg)
    assert a.stats == b.stats and a.trail == b.trail
    (ca, la), (cb, lb) = a.pipeline.snapshot(), b.pipeline.snapshot()
    assert np.array_equal(ca, cb)
    assert all(np.array_equal(la[k], lb[k]) for k in la)


def test_eval_scores_a_recorded_map_against_its_world(
    demo: DemoRun, capsys: pytest.CaptureFixture[str]
) -> None:
    demo.finish()
    assert cli.main(["eval", "--recording", str(demo.recording), "--world", WORLD, "--json"]) == 0
    score = json.loads(capsys.readouterr().out)
    assert score["world"] == WORLD
    # The walls and the panes are where the world has them (in a wrong frame both would be ~0).
    assert score["precision"] > 0.5 and score["glass_recall"] > 0.5
    assert score["recording"]["scans_mapped"] > 100


def _readable_steps(directory: Path) -> int:
    from glassbot.replay.recording import Record, read

    files = sorted(directory.glob("*.mcap")) if directory.is_dir() else []
    if not files or files[0].stat().st_size < 16:
        return 0
    return sum(1 for r in read(files) if isinstance(r, Record) and r.topic == topics.STEP)


async def test_a_daemon_killed_mid_recording_replays_up_to_the_kill_across_its_files(tmp_path: Path) -> None:
    conf, rec = tmp_path / "sim.yaml", tmp_path / "recordings"
    glassbot = [sys.executable, "-m", "glassbot"]
    sim_args = ["--world", "env1", "--lidar-port", "0", "--base-port", "0", "--daemon-config", str(conf)]
    sim = await asyncio.create_subprocess_exec(
        *glassbot, "sim", *sim_args, stdout=PIPE, stderr=subprocess.DEVNULL
    )
    try:
        assert sim.stdout is not None
        async with asyncio.timeout(60):  # the banner: the daemon's config is written
            banner = [(await sim.stdout.readline()).decode() for _ in range(3)]
        assert conf.exists(), banner
        # Small files, so that the recording rotates within seconds.
        doc = yaml.safe_load(conf.read_text())
        doc["viz"] = {"record": {"max_file_mb": 1.0, "flush_interval_s": 0.5}}
        conf.write_text(yaml.safe_dump(doc))
        daemon_args = ["daemon", "--config", str(conf), "--record", str(rec)]
        daemon = await asyncio.create_subprocess_exec(
            *glassbot, *daemon_args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        try:
            # The daemon maps while it stands: 25 scans a second go to disk, flushed twice a second.
            enough = lambda: len(list(rec.glob("*.mcap"))) >= 3 and _readable_steps(rec) >= 100  # noqa: E731
            await eventually(enough, "three files and 100 mapped scans on disk", within=120, every=0.5)
            before = _readable_steps(rec)
        finally:
            daemon.send_signal(signal.SIGKILL)
            await daemon.wait()
        assert daemon.returncode == -signal.SIGKILL
    finally:
        sim.terminate()
        await sim.wait()
    files = replay.recording_files([rec])
    cfg = replay.recorded_config(files)
    assert cfg is not None
    # In a thread: a replay maps hundreds of scans, which would hold the test's own loop.
    s = (await asyncio.to_thread(replay.replay, files, cfg)).stats
    assert s.cut, "a killed writer leaves its last chunk open"
    assert s.scans_mapped >= before
    assert s.mismatches == s.steps_unmatched == s.odometry_unmatched == s.restamped == 0
    # A later file alone: it starts inside both device sessions, and still maps from the daemon's frame.
    part = (await asyncio.to_thread(replay.replay, files[1:2], cfg)).stats
    assert part.scans_mapped > 0 and part.steps_unmatched == 0 and part.restamped > 0
