"""Mapper update per 1081-beam scan: at paper scale (the 4 m × 3.53 m room) and on the 50 m × 50 m map.

Target (the design's): ≤ 1 ms median per update. Scans are made beforehand by the test fixture's small
ray caster (glass phantoms included) along a drive, so only the mapper is timed; numba is warmed up
first. Run: `.venv/bin/python bench/bench_mapper.py`.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from glassbot.config import MapperConfig
from glassbot.mapper import GlassAwareMapper, GridSpec, RawMapper, TransparentMapper, grid_around, mirror
from glassbot.types import LaserScan, Pose2D
from tests.mapper_scans import Segment, cast, room, scan

SCANS = 300


def hall() -> list[Segment]:
    """A 40 m × 30 m floor: outer walls, a glass-walled corridor, offices, pillars; long beams."""
    segs = [
        Segment(-20, -15, 20, -15),
        Segment(20, -15, 20, 15),
        Segment(20, 15, -20, 15),
        Segment(-20, 15, -20, -15),
    ]
    for k in range(8):  # the glass corridor wall, with posts
        x0 = -18 + 4.5 * k
        segs.append(Segment(x0, 2.0, x0 + 4.3, 2.0, glass=True))
        segs.append(Segment(x0 + 4.3, 1.95, x0 + 4.5, 1.95))
    for k in range(6):  # offices on the far side
        x = -15 + 6 * k
        segs.append(Segment(x, 6.0, x, 15.0))
    for x in range(-16, 17, 8):  # pillars
        segs += [Segment(x, -8, x + 0.4, -8), Segment(x + 0.4, -8, x + 0.4, -7.6)]
    return segs


def drive(segs: list[Segment], start: Pose2D, step: float) -> list[tuple[LaserScan, Pose2D]]:
    rng = np.random.default_rng(0)
    out = []
    pose = start
    for k in range(SCANS):
        out.append((scan(cast(pose, segs, rng), stamp=k * 0.04), pose))
        pose = pose.compose(Pose2D(step, 0.0, 0.002))
    return out


def timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter_ns()
    fn()
    return (time.perf_counter_ns() - t0) / 1e3


def run(name: str, spec: GridSpec, scans: list[tuple[LaserScan, Pose2D]]) -> None:
    cfg = MapperConfig()
    mirror.compile_kernels()  # as the daemon does at start: kernels a short drive never calls
    for cls in (TransparentMapper, GlassAwareMapper, RawMapper):  # warm-up: compile or load every kernel
        w = cls(spec, cfg)
        for s, p in scans[:5]:
            w.update(s, p, True)
        w.classify()
    rows = []
    mappers = (
        ("transparent", TransparentMapper(spec, cfg)),
        ("glass-aware", GlassAwareMapper(spec, cfg)),
        ("raw", RawMapper(spec, cfg)),
    )
    for label, mapper in mappers:
        times = [timed(lambda s=s, p=p, m=mapper: m.update(s, p, True)) for s, p in scans]
        out = np.empty(spec.shape, dtype=np.int8)
        ctimes = [timed(lambda m=mapper, o=out: m.classify(o)) for _ in range(50)]
        rows.append((f"{label} update", times))
        rows.append((f"{label} classify", ctimes))
    print(f"\n{name}: grid {spec.width} x {spec.height} cells of {spec.resolution} m, {len(scans)} scans")
    print(f"{'':24} {'median µs':>10} {'p90 µs':>10} {'p99 µs':>10} {'max µs':>10}")
    for label, t in rows:
        q = statistics.quantiles(t, n=100, method="inclusive")
        print(f"{label:24} {statistics.median(t):10.1f} {q[89]:10.1f} {q[98]:10.1f} {max(t):10.1f}")


def main() -> None:
    paper = GridSpec(0.15, 34, 32, -0.6, -0.6)
    run("paper scale (4 m x 3.53 m room)", paper, drive(room(), Pose2D(0.5, 0.5, 0.6), 0.01))
    big = grid_around(MapperConfig(), 0.0, 0.0)
    run("50 m x 50 m map", big, drive(hall(), Pose2D(-17.0, 0.5, 0.0), 0.1))


if __name__ == "__main__":
    main()
