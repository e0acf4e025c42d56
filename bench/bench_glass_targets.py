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


MAPS = ("glass_aware", "planner_map")  # the glass-aware mapper's map; with the close-range layer
# The eval's targets (`WorldEval.glass_aware_targets`), as this table names them.
TARGETS = {"pane_recall_0.9": "panes", "phantoms_90pct_fewer": "phantoms", "error_truth_half_of_raw": "Eq.2"}

Scores = dict[str, dict[str, float]]
Targets = dict[str, dict[str, bool]]


def one(job: tuple[str, int, int, str]) -> tuple[str, int, int, str, Scores, Targets]:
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
    scores = {"raw": r.raw, "glass_aware": r.glass_aware, "planner_map": r.planner_map}
    return (
        world,
        method,
        seed,
        regime,
        {m: {k: float(getattr(s, k)) for k in keys} for m, s in scores.items()},
        {m: r.glass_aware_targets(scores[m]) for m in MAPS},
    )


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
    print(
        "Eq. 2 against the truth (%), phantoms, pane recall: the raw map, the glass-aware map, and the "
        "planner map (the glass-aware map with the close-range layer: what the daemon plans on)"
    )
    print(f"{'regime':<11}{'world':<15}{'m':>2}{'seed':>5}  {'raw %':>6}{'ph':>5}{'panes':>6}  "
          f"{'glass-aware %':>13}{'ph':>5}{'panes':>6}  {'planner %':>9}{'ph':>5}{'panes':>6}  "
          "targets missed (glass-aware; planner)")  # fmt: skip
    met = {m: dict.fromkeys(TARGETS.values(), 0) for m in MAPS}
    with ProcessPoolExecutor(args.jobs) as ex:
        for world, method, seed, regime, scores, targets in ex.map(one, jobs):
            raw = scores["raw"]
            cols, notes = [], []
            for m in MAPS:
                g = scores[m]
                miss = [TARGETS[k] for k, ok in targets[m].items() if not ok]
                for k in met[m]:
                    met[m][k] += k not in miss
                width = 13 if m == "glass_aware" else 9
                cols.append(f"{g['error_rate_truth']:{width}.2f}{g['phantoms']:5.0f}{g['pane_recall']:6.2f}")
                notes.append(", ".join(miss) or "-")
            r_cols = f"{raw['error_rate_truth']:6.2f}{raw['phantoms']:5.0f}{raw['pane_recall']:6.2f}"
            head = f"{regime:<11}{world:<15}{method:>2}{seed:>5}"
            print(f"{head}  {r_cols}  {'  '.join(cols)}  {'; '.join(notes)}", flush=True)
    n = len(jobs)
    for m in MAPS:
        c = met[m]
        print(
            f"{m}: met in {n} drives: pane recall ≥ 0.9: {c['panes']}; phantoms ≥ 90 % fewer: "
            f"{c['phantoms']}; Eq. 2 ≤ half the raw map's: {c['Eq.2']}"
        )


if __name__ == "__main__":
    main()
