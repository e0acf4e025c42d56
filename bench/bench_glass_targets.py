"""Issue 12's targets for the glass-aware map, over every built-in world, both drives, seeds and both
laser regimes: pane recall ≥ 0.9, phantoms ≥ 90 % fewer than the raw map's, Eq. 2 against the truth
at most half the raw map's.

    .venv/bin/python bench/bench_glass_targets.py [--seeds 0 1 2 3 4] [--worlds env1 ...] [--jobs 2]

The regimes: "calibrated" is the laser model's default (first echo, clean panes: dense mirror
ghosts); "sparse" is a strongest-echo receiver and dusty panes (glass_backscatter 0.0005: the pane
echoes, ghosts are rare). A benchmark, not a test: it measures and prints, it asserts nothing.
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor

REGIMES = {
    "calibrated": {},
    "sparse": {"echo": "strongest", "glass_backscatter": 0.0005},
}


def one(job: tuple[str, int, int, str]) -> tuple[str, int, int, str, dict[str, float], dict[str, float]]:
    import logging

    import structlog

    from glassbot.evaluation.evaluate import EvalSettings, evaluate_world
    from glassbot.sim.laser import LaserParams
    from glassbot.sim.world import World

    structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.WARNING))
    world, method, seed, regime = job
    laser = LaserParams(**REGIMES[regime])  # type: ignore[arg-type]
    r = evaluate_world(
        World.load(world), EvalSettings(seed=seed, method=method, laser=laser), alignment=False
    )
    keys = ("error_rate_truth", "phantoms", "pane_recall")
    raw = {k: float(getattr(r.raw, k)) for k in keys}
    glass = {k: float(getattr(r.glass_aware, k)) for k in keys}
    return world, method, seed, regime, raw, glass


def main() -> None:
    from glassbot.sim.world import World, builtin_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", nargs="*", default=None)
    ap.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--regimes", nargs="*", choices=sorted(REGIMES), default=sorted(REGIMES))
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args()
    worlds = args.worlds or [
        w for w in builtin_names() if {"method1", "method2"} <= set(World.load(w).drives)
    ]
    jobs = [(w, m, s, g) for g in args.regimes for w in worlds for m in (1, 2) for s in args.seeds]
    print(f"{'regime':<11}{'world':<15}{'m':>2}{'seed':>5}  {'raw %':>6}{'ph':>5}{'panes':>6}  "
          f"{'glass-aware %':>13}{'ph':>5}{'panes':>6}  targets missed")  # fmt: skip
    met = {"pane_recall": 0, "phantoms": 0, "error": 0}
    with ProcessPoolExecutor(args.jobs) as ex:
        for world, method, seed, regime, raw, glass in ex.map(one, jobs):
            miss = []
            if glass["pane_recall"] >= 0.9:
                met["pane_recall"] += 1
            else:
                miss.append("panes")
            if glass["phantoms"] <= 0.1 * raw["phantoms"]:
                met["phantoms"] += 1
            else:
                miss.append("phantoms")
            if glass["error_rate_truth"] <= 0.5 * raw["error_rate_truth"]:
                met["error"] += 1
            else:
                miss.append("Eq.2")
            r_cols = f"{raw['error_rate_truth']:6.2f}{raw['phantoms']:5.0f}{raw['pane_recall']:6.2f}"
            g_cols = f"{glass['error_rate_truth']:13.2f}{glass['phantoms']:5.0f}{glass['pane_recall']:6.2f}"
            print(
                f"{regime:<11}{world:<15}{method:>2}{seed:>5}  {r_cols}  {g_cols}  {', '.join(miss) or '-'}",
                flush=True,
            )
    n = len(jobs)
    print(
        f"\nmet in {n} drives: pane recall ≥ 0.9: {met['pane_recall']}; phantoms ≥ 90 % fewer: "
        f"{met['phantoms']}; Eq. 2 ≤ half the raw map's: {met['error']}"
    )


if __name__ == "__main__":
    main()
