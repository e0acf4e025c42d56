"""Where the raw-LRF map lands: the calibration check of the laser model (docs/simulation.md).

The laser model's free parameters are tuned only against the raw-LRF map ("using only data from
LRF", Table 3: 12.26 / 19.57 / 21.40 % by Eq. 2 in env1-env3), never against the paper's mapper.
This prints, for the defaults, Eq. 2 of the raw map against the paper-style baseline (panes made
opaque) and against the ground truth, per environment and driving method: at the default seed, over
seeds 0-4 (mean ± sd), and over the nine grid alignments of `glassbot eval` (min/mean/max).

With --scan it also varies the free parameters (echo selection, pane backscatter, specular spread,
fading shape) and prints the raw map's mean Eq. 2 over env1-env3, both methods and seeds 0-2: the
table the defaults were chosen from (the setting nearest to the paper's band, among the physically
plausible ones). The algorithm's map is not looked at.

Run: .venv/bin/python bench/bench_calibration.py [--scan]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time

from glassbot.evaluation.evaluate import (
    PAPER_TABLE3,
    EvalSettings,
    alignment_sweep,
    eval_grid,
    grid_maps,
    scores_on,
    simulate_world,
)
from glassbot.sim.laser import LaserParams
from glassbot.sim.world import World

PAPER = ("env1", "env2", "env3")
BAND = (12.0, 21.5)  # the paper's raw-LRF figures span 12.26-21.40 %


def raw_errors(world: World, settings: EvalSettings, *, alignment: bool = False) -> tuple[float, float, str]:
    """Eq. 2 of the raw map (paper-style baseline, truth) and, if asked, its spread over alignments."""
    runs = simulate_world(world, settings)
    spec = eval_grid(world, settings.config.mapper.resolution_m)
    p = scores_on(grid_maps(runs, spec, settings), settings)
    spread = ""
    if alignment:
        a = alignment_sweep(runs, spec, settings)
        spread = f"{a.raw_error.low:5.2f}/{a.raw_error.mean:5.2f}/{a.raw_error.high:5.2f}"
    return p.raw.error_rate, p.raw.error_rate_truth, spread


def where_it_lands(laser: LaserParams) -> None:
    print(f"laser: {laser}")
    print(
        f"{'world':<8}{'method':>7}{'paper %':>9}{'seed 0':>9}{'truth':>8}{'seeds 0-4':>15}"
        f"{'alignments':>20}  band {BAND[0]:g}-{BAND[1]:g} %"
    )
    for name in PAPER:
        world = World.builtin(name)
        for method in (1, 2):
            per_seed = []
            first = (0.0, 0.0, "")
            for seed in range(5):
                settings = EvalSettings(seed=seed, method=method, laser=laser)
                r = raw_errors(world, settings, alignment=seed == 0)
                per_seed.append(r[0])
                if seed == 0:
                    first = r
            m, sd = statistics.mean(per_seed), statistics.stdev(per_seed)
            where = "below" if first[0] < BAND[0] else "above"
            inside = "inside" if BAND[0] <= first[0] <= BAND[1] else where
            print(
                f"{name:<8}{method:>7}{PAPER_TABLE3[name][0]:>9.2f}{first[0]:>9.2f}{first[1]:>8.2f}"
                f"{f'{m:.2f} ± {sd:.2f}':>15}{first[2]:>20}  {inside}"
            )


def scan() -> None:
    print("\nfree parameters: raw map's Eq. 2 (paper-style baseline), env1-3, methods 1-2, seeds 0-2")
    print(
        f"{'echo':<10}{'backscatter':>12}{'spread °':>9}{'fading k':>9}{'mean %':>8}{'min %':>7}{'max %':>7}"
    )
    worlds = [World.builtin(n) for n in PAPER]
    for echo, b, spread, k in itertools.product(
        ("first", "strongest"), (0.0, 1e-5, 3e-5, 1e-4, 5e-4), (1.0, 2.0, 4.0), (1, 4)
    ):
        laser = LaserParams(echo=echo, glass_backscatter=b, specular_spread_deg=spread, fading_shape=k)
        values = [
            raw_errors(w, EvalSettings(seed=seed, method=method, laser=laser))[0]
            for w in worlds
            for method in (1, 2)
            for seed in range(3)
        ]
        print(
            f"{echo:<10}{b:>12g}{spread:>9g}{k:>9}{statistics.mean(values):>8.2f}{min(values):>7.2f}"
            f"{max(values):>7.2f}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scan", action="store_true", help="also vary the free parameters (minutes)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    raw_errors(World.builtin("env1"), EvalSettings())  # warm up numba
    where_it_lands(LaserParams())
    if args.scan:
        scan()
    print(f"\n({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
