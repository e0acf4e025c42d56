"""How much Eq. 2 moves when the true poses move a little: the floor under issue 13's eval target.

    .venv/bin/python bench/bench_pose_sensitivity.py [--worlds env1 ...] [--methods 1 2] [--seeds 0 1 2 3 4]
        [--shift-m 0.01] [--turn-deg 0.2] [--jobs 2]

Each world's drive is mapped from its true poses, then from the true poses shifted by ±`shift-m` in
x, ±`shift-m` in y and turned by ±`turn-deg` (six maps), with the same scans. Printed per drive and
map (raw, algorithm, glass-aware): Eq. 2 against the truth from the true poses, and the largest change
any of the six shifts makes. A map built from corrected odometry whose poses are off by that much
cannot be expected nearer its true-pose map than this. A benchmark: it measures, it asserts nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from concurrent.futures import ProcessPoolExecutor

MAPS = ("raw", "algorithm", "glass_aware")


def one(job: tuple[str, int, int, float, float]) -> tuple[str, int, int, dict[str, tuple[float, float]]]:
    import logging

    import structlog

    from glassbot.evaluation.evaluate import EvalSettings, WorldRuns, evaluate_runs, simulate_world
    from glassbot.sim.world import World
    from glassbot.types import Pose2D

    structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.WARNING))
    world, method, seed, shift_m, turn_deg = job
    settings = EvalSettings(seed=seed, method=method)
    runs = simulate_world(World.load(world), settings)

    def eq2(r: WorldRuns) -> dict[str, float]:
        e = evaluate_runs(r, settings, alignment=False)
        return {m: float(getattr(e, m).error_rate_truth) for m in MAPS}

    base = eq2(runs)
    worst = dict.fromkeys(MAPS, 0.0)
    t = math.radians(turn_deg)
    for dx, dy, dth in (
        (shift_m, 0, 0), (-shift_m, 0, 0), (0, shift_m, 0), (0, -shift_m, 0), (0, 0, t), (0, 0, -t),
    ):  # fmt: skip

        def moved(p: Pose2D, dx: float = dx, dy: float = dy, dth: float = dth) -> Pose2D:
            return Pose2D(p.x + dx, p.y + dy, p.theta + dth)

        glass = dataclasses.replace(
            runs.glass,
            robot=tuple(map(moved, runs.glass.robot)),
            sensor=tuple(map(moved, runs.glass.sensor)),
        )
        for m, v in eq2(dataclasses.replace(runs, glass=glass)).items():
            worst[m] = max(worst[m], abs(v - base[m]))
    return world, method, seed, {m: (base[m], worst[m]) for m in MAPS}


def main() -> None:
    from glassbot.sim.world import World, builtin_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", nargs="*", default=None)
    ap.add_argument("--methods", nargs="*", type=int, default=[1, 2])
    ap.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--shift-m", type=float, default=0.01)
    ap.add_argument("--turn-deg", type=float, default=0.2)
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args()
    worlds = args.worlds or [
        w for w in builtin_names() if {"method1", "method2"} <= set(World.load(w).drives)
    ]
    jobs = [(w, m, s, args.shift_m, args.turn_deg) for m in args.methods for s in args.seeds for w in worlds]
    print(f"Eq. 2 against the truth (%) from the true poses, and its largest change when they are shifted "
          f"by ±{args.shift_m:g} m in x or y or turned by ±{args.turn_deg:g}°")  # fmt: skip
    print(f"{'world':<15}{'m':>2}{'seed':>5}" + "".join(f"{m:>20}" for m in MAPS))
    over = cases = 0
    with ProcessPoolExecutor(args.jobs) as ex:
        for world, method, seed, figures in ex.map(one, jobs):
            cols = "".join(f"{b:12.2f} ±{d:5.2f}" for b, d in figures.values())
            print(f"{world:<15}{method:>2}{seed:>5}{cols}", flush=True)
            cases += len(figures)
            over += sum(d > 1.0 for _, d in figures.values())
    print(f"\nmoved by more than 1 point in {over} of {cases} (drive, map) cases")


if __name__ == "__main__":
    main()
