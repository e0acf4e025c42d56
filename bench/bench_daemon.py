"""The daemon over a simulated mission: scan-to-command latency and the daemon's share of one core.

The simulator runs in a subprocess (`glassbot sim`), so this process holds the daemon alone and its
CPU time is the daemon's. The design's targets: latency ≤ 5 ms p99; ≤ 15 % of one core at 25 Hz.

`--viz` runs the mission three times: without the live view, with a Foxglove viewer connected (a
subprocess subscribed to every channel), and with the viewer and an MCAP recording, and compares.

    .venv/bin/python bench/bench_daemon.py [--world env1] [--goal destination] [--viz]
"""

from __future__ import annotations

import argparse
import asyncio
import re
import socket
import sys
import tempfile
import time
from asyncio.subprocess import PIPE
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from glassbot import log
from glassbot.config import Config
from glassbot.daemon import Daemon, warm_up
from glassbot.demo import daemon_config, run_mission
from glassbot.sim.runner import Endpoints
from glassbot.sim.world import World
from glassbot.types import Pose2D
from glassbot.viz import with_viz

LISTEN = re.compile(r"lidar at (?P<host>[\d.]+):(?P<port>\d+), base at (?P<base>\S+),")


@dataclass
class Run:
    label: str
    mission: dict[str, object]
    scans: int
    wall: float
    cpu: float
    latencies_ms: np.ndarray[tuple[int], np.dtype[np.float64]]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def bench(world_name: str, goal_name: str, viz: str = "off") -> Run:
    """One mission; `viz` is "off", "viewer" (live view, a viewer connected) or "viewer+record"."""
    world = World.load(world_name)
    argv = ["-m", "glassbot", "sim", "--world", world_name, "--lidar-port", "0", "--base-port", "0"]
    sim = await asyncio.create_subprocess_exec(sys.executable, *argv, "--log-level", "warning", stdout=PIPE)
    try:
        assert sim.stdout is not None
        line = (await sim.stdout.readline()).decode()
        m = LISTEN.search(line)
        if m is None:
            raise SystemExit(f"unexpected output from glassbot sim: {line!r}")
        eps = Endpoints(m["host"], int(m["port"]), m["base"])
        with tempfile.TemporaryDirectory() as tmp:
            cfg = daemon_config(Config(), eps, Path(tmp), mission_timeout_s=300)
            port = free_port()
            if viz != "off":
                cfg = with_viz(cfg, port, str(Path(tmp) / "run.mcap") if "record" in viz else None)
            daemon = Daemon(cfg, state_dir=Path(tmp))
            g = world.goals[goal_name]
            goal_in_map = world.start.inverse().compose(Pose2D(g.x, g.y))
            goal = (goal_in_map.x, goal_in_map.y)
            runner = asyncio.create_task(daemon.run())
            viewer = None
            if viz != "off":  # in a process of its own: its reading must not load the daemon's loop
                viewer_argv = ["-m", "tests.fakes.foxglove_client", "127.0.0.1", str(port)]
                viewer = await asyncio.create_subprocess_exec(sys.executable, *viewer_argv, stdout=PIPE)
            await daemon.lidar.up.wait()
            await daemon.base.up.wait()
            daemon.latencies.clear()
            cpu0, wall0, scans0 = time.process_time(), time.monotonic(), daemon.scans
            status = await run_mission(daemon, goal, 330)
            cpu, wall, scans = time.process_time() - cpu0, time.monotonic() - wall0, daemon.scans - scans0
            lat = np.array(daemon.latencies) * 1000.0
            daemon.stopping.set()
            await runner
            if viewer is not None:
                viewer.terminate()
                out, _ = await viewer.communicate()
                print(f"  {viz}: {out.decode().strip() or 'the viewer printed nothing'}")
    finally:
        sim.terminate()
        await sim.wait()
    return Run(viz, status["mission"], scans, wall, cpu, lat)


def report(run: Run) -> None:
    mission, lat = run.mission, run.latencies_ms
    print(f"mission: {mission['state']} in {mission['elapsed_s']:.1f} s, {mission['replans']} replans")
    print(f"scans processed: {run.scans} in {run.wall:.1f} s ({run.scans / run.wall:.1f} Hz)")
    p50, p90, p99 = np.percentile(lat, [50, 90, 99])
    print(
        f"scan-to-command latency (ms): p50 {p50:.3f}  p90 {p90:.3f}  p99 {p99:.3f}  max {lat.max():.3f}"
        "  (target p99 <= 5)"
    )
    print(
        f"daemon CPU: {run.cpu:.2f} s of {run.wall:.1f} s = {100 * run.cpu / run.wall:.1f} % of one core"
        "   (target <= 15 %)"
    )


async def compare(world_name: str, goal_name: str) -> None:
    runs = [await bench(world_name, goal_name, viz) for viz in ("off", "viewer", "viewer+record")]
    print(f"{'live view':<16} {'scans':>6} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} {'CPU %':>6}")
    for r in runs:
        p50, p99 = np.percentile(r.latencies_ms, [50, 99])
        print(
            f"{r.label:<16} {r.scans:>6} {p50:>8.3f} {p99:>8.3f} {r.latencies_ms.max():>8.3f} "
            f"{100 * r.cpu / r.wall:>6.1f}"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--world", default="env1")
    p.add_argument("--goal", default="destination")
    p.add_argument("--viz", action="store_true", help="compare: no live view, a viewer, a viewer + recording")
    args = p.parse_args()
    log.setup("warning")
    warm_up(Config())
    if args.viz:
        asyncio.run(compare(args.world, args.goal))
    else:
        report(asyncio.run(bench(args.world, args.goal)))


if __name__ == "__main__":
    main()
