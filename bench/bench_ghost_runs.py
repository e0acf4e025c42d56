"""How regular is the simulated reflection noise, as Algorithm 1 sees it?

Algorithm 1 tells an opaque surface from reflection noise by the run of consecutive beams that end in
one cell (lines 6-9): a run of more than TH_non-glass beams is scored as opaque at line 10 and never
looked at again; only shorter runs reach the glass search of lines 11-23. The paper's Table 1 sets
TH_non-glass = 5 from its own LMS100 data, and section 4 describes that reflection noise as
intermittent ("not detected continuously; however, ... regularly"), i.e. short runs.

For env1-env3, method 1 (one scan per pose at 25 Hz, true poses, the mapper's 15 cm grid), this
splits the runs of beams in one cell by the echo that made them (a run is a phantom run when most of
its beams are reflected paths) and prints, per laser configuration, the median run length and the
share of runs long enough for line 10, for the phantoms and for real walls; then the eval's phantom
reduction under the same configuration. Run: .venv/bin/python bench/bench_ghost_runs.py
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from glassbot.config import Config
from glassbot.evaluation.evaluate import EvalSettings, eval_grid, evaluate_world
from glassbot.mapper.geometry import scan_cells
from glassbot.sim.laser import (
    LMS100_ANGLE_INCREMENT,
    LMS100_ANGLE_MIN,
    LMS100_BEAMS,
    Echo,
    LaserModel,
    LaserParams,
    sensor_pose,
)
from glassbot.sim.world import World
from glassbot.types import LaserScan

CONFIGS: tuple[tuple[str, LaserParams], ...] = (
    ("calibrated (first echo, clean pane, k=1)", LaserParams()),
    ("aperture-averaged fading (k=64)", LaserParams(fading_shape=64)),
    ("dusty pane (b=1e-4)", LaserParams(glass_backscatter=1e-4)),
    ("strongest echo, dusty pane (b=5e-4)", LaserParams(echo="strongest", glass_backscatter=5e-4)),
)


def runs_of(cells: npt.NDArray[np.int64], echo: npt.NDArray[np.int8]) -> list[tuple[int, int]]:
    """(length, majority echo kind) of every run of consecutive beams that end in one cell."""
    out: list[tuple[int, int]] = []
    start = 0
    for i in range(1, len(cells) + 1):
        if i == len(cells) or cells[i] != cells[start]:
            if cells[start] >= 0:
                kinds = np.bincount(echo[start:i], minlength=len(Echo))
                out.append((i - start, int(np.argmax(kinds))))
            start = i
    return out


def collect(world: World, params: LaserParams, seed: int = 0) -> dict[int, list[int]]:
    cfg = Config()
    mc = cfg.mapper
    spec = eval_grid(world, mc.resolution_m)
    model = LaserModel(np.random.default_rng(seed), params)
    cells = np.empty(LMS100_BEAMS, dtype=np.int64)
    lengths: dict[int, list[int]] = {int(k): [] for k in Echo}
    for pose in world.trajectory("method1").poses():
        sensor = sensor_pose(pose, cfg.lidar.mount)
        scan = model.scan(world, sensor)
        beams = LaserScan(scan.ranges, LMS100_ANGLE_MIN, LMS100_ANGLE_INCREMENT, 0.0)
        scan_cells(scan.ranges, beams, sensor, mc.d_min_m, mc.d_max_m, spec=spec, out=cells)
        for length, kind in runs_of(cells, scan.echo):
            lengths[kind].append(length)
    return lengths


def describe(lengths: list[int], long_run: int) -> str:
    if not lengths:
        return f"{'-':>7} {'-':>7} {0:>7}"
    a = np.asarray(lengths)
    return f"{np.median(a):7.0f} {100 * np.mean(a >= long_run):6.0f}% {len(a):7d}"


def main() -> None:
    th = Config().mapper.th_non_glass
    long_run = th + 1  # a run of n beams counts n − 1 repeats at line 7
    print(f"runs of beams in one cell, env1-env3 method 1; 'long' = at least {long_run} beams (WDC ≥ {th})")
    print(
        f"{'laser':<42} {'world':<5} {'phantom: median':>15} {'long':>7} {'runs':>7}"
        f" {'wall: median':>13} {'long':>7} {'runs':>7} {'phantoms fall':>14}"
    )
    for label, params in CONFIGS:
        for name in ("env1", "env2", "env3"):
            world = World.builtin(name)
            lengths = collect(world, params)
            walls = lengths[Echo.OPAQUE] + lengths[Echo.TRANSMITTED]
            result = evaluate_world(world, EvalSettings(laser=params), alignment=False)
            print(
                f"{label:<42} {name:<5} {describe(lengths[Echo.PHANTOM], long_run):>31}"
                f" {describe(walls, long_run):>29} {100 * result.phantom_reduction:13.0f}%"
            )


if __name__ == "__main__":
    main()
