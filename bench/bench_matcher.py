"""Scan-to-map matching per 1081-beam scan on the 50 m × 50 m map: the daemon's per-scan cost.

Target (issue 13): the matcher ≤ 2 ms per scan (median). A drive through the 40 m × 30 m floor of
bench_mapper (glass corridor, offices, pillars; the scans cast beforehand by the test fixture's ray
caster) is mapped by the daemon's mapper while the estimator corrects noisy odometry
(P3-DX-like: 0.01 m/√m, 0.03 rad/√rad, 0.01 rad/√m) by matching every scan. Timed separately:

- `locate`: the correlative search and the refinement around the odometry prior (the matcher);
- `update_map`: the scan's echoes into the cells' statistics and the new targets from the classes
  (the map's upkeep, per scan, beside the mapper's own update);
- the wide search after an outage (±1 m, ±30°) and the global search of the whole map, once each.

Run: `.venv/bin/python bench/bench_matcher.py`.
"""

from __future__ import annotations

import math
import random
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.bench_mapper import SCANS, drive, hall
from glassbot.config import Config
from glassbot.localization import PoseEstimator
from glassbot.mapper import grid_around, make_mapper
from glassbot.mapper.geometry import sensor_pose
from glassbot.sim.robot import OdometryNoise, odometry_step
from glassbot.types import Pose2D


def ms(t0: int) -> float:
    return (time.perf_counter_ns() - t0) / 1e6


def main() -> None:
    cfg = Config()
    spec = grid_around(cfg.mapper, 0.0, 0.0)
    # The laser's poses of the drive; the robot's are the same here (a mount at the origin).
    mount = cfg.lidar.mount.__class__(0.0, 0.0, 0.0)
    scans = drive(hall(), Pose2D(-15.0, 0.0, 0.0), 0.04)
    noise, rng = OdometryNoise(0.01, 0.03, 0.01), random.Random(0)
    for rounds in ("warm-up", "timed"):
        mapper = make_mapper(spec, cfg.mapper)
        est = PoseEstimator(spec, cfg.localization, mount, cfg.mapper.d_min_m, cfg.mapper.d_max_m)
        classes = mapper.classify()
        odom = scans[0][1]
        locate: list[float] = []
        upkeep: list[float] = []
        errors: list[float] = []
        for k, (scan, true) in enumerate(scans):
            if k:
                step = scans[k - 1][1].inverse().compose(true)
                odom = odometry_step(
                    odom, math.copysign(math.hypot(step.x, step.y), step.x), step.theta, noise, rng
                )
            t0 = time.perf_counter_ns()
            robot = est.locate(scan, odom).pose
            locate.append(ms(t0))
            sensor = sensor_pose(robot, mount)
            mapper.update(scan, sensor, k > 0)
            mapper.classify(out=classes)
            t0 = time.perf_counter_ns()
            est.update_map(scan, sensor, mapper, classes)
            upkeep.append(ms(t0))
            errors.append(robot.distance_to(true))
        if rounds == "warm-up":
            est.warm_up(scans[-1][0], classes)
            continue
        matched = est.stats["matches"]
        print(f"50 m map ({spec.width} x {spec.height} cells), {SCANS} scans, {matched} matched")
        for name, times in (("locate (the matcher)", locate[20:]), ("update_map (upkeep)", upkeep[20:])):
            q = statistics.quantiles(times, n=100)
            med, top = statistics.median(times), max(times)
            print(f"  {name:22s} median {med:6.3f} ms   p99 {q[98]:6.3f} ms   max {top:6.3f} ms")
        print(
            f"  pose error: median {statistics.median(errors) * 100:.1f} cm, max {max(errors) * 100:.1f} cm"
        )
        last_scan, last_true = scans[-1]
        est.relocalize("bench")
        t0 = time.perf_counter_ns()
        found = est.locate(last_scan, last_true.compose(Pose2D(0.6, -0.3, math.radians(20.0))))
        spent, off = ms(t0), found.pose.distance_to(last_true) * 100
        print(f"  wide search (±1 m, ±30°): {spent:7.1f} ms, {off:.1f} cm off")
        est.search_globally(classes, "bench")
        t0 = time.perf_counter_ns()
        found = est.locate(last_scan, Pose2D())
        spent, off = ms(t0), found.pose.distance_to(last_true) * 100
        verdict = "found" if found.trusted else "not found"
        print(f"  global search:            {spent:7.1f} ms, {verdict} {off:.1f} cm off")


if __name__ == "__main__":
    main()
