"""How long one simulated LMS100 sweep takes: 1081 beams, in env1 and in a 100-segment world.

Run: .venv/bin/python bench/bench_laser.py  (target: ≤ 5 ms per scan in the 100-segment world)
"""

from __future__ import annotations

import math
import time

import numpy as np

from glassbot.config import RobotConfig
from glassbot.sim.laser import LaserModel
from glassbot.sim.world import World
from glassbot.types import Pose2D


def hundred_segment_world() -> World:
    """A 10 m × 8 m hall (4 walls) split by a glass wall of 20 panes and 19 posts: 4 + 20 + 76 = 100."""
    data = {
        "version": 1,
        "name": "bench100",
        "walls": [{"points": [[0, 0], [10, 0], [10, 8], [0, 8]], "closed": True}],
        "glass_walls": [{"from": [0.5, 4.0], "to": [9.5, 4.0], "panes": 20}],
        "start": {"x": 5.0, "y": 2.0},
    }
    return World.from_mapping(data, "bench100")


def bench(world: World, poses: list[Pose2D], repeat: int) -> list[float]:
    laser = LaserModel(np.random.default_rng(0))
    laser.scan(world, poses[0])  # compile (or load the numba cache)
    times = []
    for k in range(repeat):
        pose = poses[k % len(poses)]
        t0 = time.perf_counter()
        laser.scan(world, pose)
        times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    rng = np.random.default_rng(1)
    rows = []
    for world in (World.builtin("env1"), hundred_segment_world()):
        x0, y0, x1, y1 = world.bounds()
        poses = []
        while len(poses) < 50:
            p = Pose2D(rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-math.pi, math.pi))
            if not world.footprint_collides(p, RobotConfig()):
                poses.append(p)
        times = np.array(bench(world, poses, 400)) * 1e3
        rows.append(
            (world.name, len(world.segments), np.median(times), np.percentile(times, 90), times.max())
        )
    print(f"{'world':<10} {'segments':>8} {'median ms':>10} {'p90 ms':>8} {'max ms':>8}")
    for name, n, med, p90, mx in rows:
        print(f"{name:<10} {n:>8} {med:>10.2f} {p90:>8.2f} {mx:>8.2f}")


if __name__ == "__main__":
    main()
