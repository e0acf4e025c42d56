"""Table 3 in simulation: the raw-LRF map and the algorithm's map of one drive, scored by Eq. 2.

Two baselines, both named wherever a figure is printed (docs/algorithm.md, "`glassbot eval`"):

- **paper** — section 6.2.2's baseline (Figure 13a): "the map generated if the transparent obstacles
  are transferred to opaque". The same drive, the same laser (same seed, so the same per-run bias),
  in `World.with_glass_opaque()`, mapped by the raw-LRF mapper (in an opaque room there is no
  reflection noise to remove), binarised: 1 where hits > `baseline_threshold`. It holds only what the
  laser saw from the drive: walls hidden behind the panes are 0 in it.
- **truth** — the world's ground-truth raster (`World.rasterize`): every cell a surface passes
  through or a solid covers, glass counted as obstacle. What safety needs; F1, glass recall and
  phantoms are always against it.

Equation 2 binarises the result, `cell_result > threshold`, on each map's counter layer: the raw
map's hits, the algorithm's SDC. The default threshold 0 makes every cell the map marks a 1 — for the
algorithm candidates included (the SDC map as the paper draws it). The daemon's planner blocks only
OBSTACLE (SDC ≥ 5) by default (`planner.candidates_blocked`); the sweep's T = 4 row is that map. The
sweep shows how much the figures depend on the threshold.

Eq. 2 divides by n·m: the grid covers the world's bounding box (the paper's maps cover the 4 m ×
3.53 m room) with one cell to spare on each side so that an echo a bias beyond a wall still lands on
the grid; the rates are computed over the cells that overlap the bounding box (`room_window`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import msgspec
import numpy as np
import numpy.typing as npt

from glassbot.config import Config, MapperConfig
from glassbot.evaluation.simulate import (
    PoseError,
    Recording,
    build_close_range,
    build_map,
    localized,
    record_drive,
)
from glassbot.mapper import metrics
from glassbot.mapper.glass_aware import GlassAwareMapper
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapper.raw import RawMapper
from glassbot.mapper.transparent import TransparentMapper
from glassbot.sim.laser import LaserParams
from glassbot.sim.robot import OdometryNoise
from glassbot.sim.world import Raster, World, WorldError

# Table 3 of the paper: error rate (%) against the baseline, "using only data from LRF" and "using
# LRF and the algorithm", environments 1-3 (section 6.4).
PAPER_TABLE3: dict[str, tuple[float, float]] = {
    "env1": (12.26, 6.45),
    "env2": (19.57, 7.20),
    "env3": (21.40, 4.73),
}

# Section 6.2.1's driving methods, as the world files name their drives.
METHODS: dict[int, str] = {1: "method1", 2: "method2"}
METHOD_TEXT: dict[int, str] = {
    1: "alongside the glass wall at 30 cm",
    2: "towards the glass at 45°, then parallel to it at 30 cm",
}

DEFAULT_SWEEP: tuple[float, ...] = (0, 1, 2, 4, 8, 16, 32, 64)
DEFAULT_BASELINE_SWEEP: tuple[float, ...] = (0, 1, 4, 16)

Window = tuple[slice, slice]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, slots=True)
class EvalSettings:
    """Everything an evaluation depends on; the same settings give the same figures."""

    seed: int = 0
    method: int = 1
    threshold: float = 0.0  # Eq. 2: a result cell is 1 where its count > threshold
    baseline_threshold: float = 0.0  # the paper-style baseline: 1 where its hits > this
    sweep: tuple[float, ...] = DEFAULT_SWEEP
    baseline_sweep: tuple[float, ...] = DEFAULT_BASELINE_SWEEP
    laser: LaserParams = field(default_factory=LaserParams)
    # Odometry error of the poses the raw and the algorithm's maps are built from (zero: true poses).
    # The baseline is always built from true poses: the paper's "most optimized" map.
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    # Correct those poses by scan-to-map matching, as the daemon does (`simulate.localized`).
    match: bool = False
    config: Config = field(default_factory=Config)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be 1 or 2 (section 6.2.1), got {self.method}")


def eval_grid(world: World, resolution: float) -> GridSpec:
    """A grid over the world's bounding box, centred on it, with one spare cell on every side.

    Centred on the room (as the daemon's map is centred on its start), not on a corner: the paper's
    rooms put walls and panes on multiples of 15 cm from the corner, exactly on cell boundaries,
    where a millimetre of noise decides the row.
    """
    x0, y0, x1, y1 = world.bounds()
    w = math.ceil((x1 - x0) / resolution - 1e-9) + 2
    h = math.ceil((y1 - y0) / resolution - 1e-9) + 2
    return GridSpec(
        resolution, w, h, (x0 + x1) / 2.0 - w * resolution / 2.0, (y0 + y1) / 2.0 - h * resolution / 2.0
    )


def room_window(world: World, spec: GridSpec) -> Window:
    """The cells that overlap the world's bounding box: Eq. 2's n × m."""
    x0, y0, x1, y1 = world.bounds()
    r0, c0 = spec.world_to_cell(x0, y0)
    r1, c1 = spec.world_to_cell(x1, y1)
    r0, c0 = max(r0, 0), max(c0, 0)
    r1, c1 = min(r1, spec.height - 1), min(c1, spec.width - 1)
    return slice(r0, r1 + 1), slice(c0, c1 + 1)


@dataclass(frozen=True, slots=True)
class MapScore(metrics.MapScores):
    """One binarised map against both baselines: the safety measures against the truth, and Eq. 2."""

    error_rate: float  # Eq. 2 (%) against the paper-style baseline
    error_rate_truth: float  # Eq. 2 (%) against the ground truth
    pane_recall: float  # glass recall on pane cells alone (posts and frames excluded)
    occupied: int  # cells binarised to 1


def score_map(counts: npt.NDArray[Any], baseline: BoolArray, truth: Raster, threshold: float) -> MapScore:
    """Eq. 2 of `counts > threshold` against the baseline and the truth, and the safety measures."""
    predicted = metrics.binarise(counts, threshold)
    return MapScore(
        **metrics.score(predicted, truth.occupied, truth.glass).as_dict(),
        error_rate=metrics.error_rate(counts, baseline, threshold),
        error_rate_truth=metrics.error_rate(counts, truth.occupied, threshold),
        pane_recall=metrics.glass_recall(predicted, truth.panes),
        occupied=int(np.count_nonzero(predicted)),
    )


@dataclass(frozen=True, slots=True)
class WorldRuns:
    """The simulated drives of one world (glass and opaque twin), ready to map any number of times."""

    world: World
    method: int
    drive: str
    glass: Recording
    opaque: Recording


def method_drive(world: World, method: int) -> str:
    drive = METHODS[method]
    if drive not in world.drives:
        have = ", ".join(world.drives) or "none"
        raise WorldError(f"{world.source}: no drive {drive!r} for method {method} (the world has: {have})")
    return drive


def simulate_world(world: World, settings: EvalSettings) -> WorldRuns:
    """Drive the world and its opaque twin along the same trajectory with the same laser."""
    cfg = settings.config
    drive = method_drive(world, settings.method)
    scan = functools.partial(
        record_drive,
        drive=drive,
        seed=settings.seed,
        laser=settings.laser,
        mount=cfg.lidar.mount,
        rate_hz=float(cfg.lidar.scan_frequency_hz),
    )
    glass = scan(world, odometry=settings.odometry)
    if settings.match:
        glass = localized(glass, eval_grid(world, cfg.mapper.resolution_m), cfg)
    # The baseline, "the most optimized" map: the same drive, placed at the true poses.
    opaque = scan(world.with_glass_opaque(), trajectory=glass.trajectory)
    return WorldRuns(world, settings.method, drive, glass, opaque)


@dataclass(frozen=True, slots=True)
class GridMaps:
    """The three maps of one world on one grid, cropped to Eq. 2's window, with the truth."""

    spec: GridSpec
    window: Window
    truth: Raster
    baseline_hits: npt.NDArray[np.int64]  # the opaque twin's raw map
    raw_hits: npt.NDArray[np.int64]
    sdc: npt.NDArray[np.int64]
    scans_moved: int
    # The glass-aware mapper's obstacles as counts (direct hits, at least 1): None when not built.
    glass_aware: npt.NDArray[np.int64] | None = None
    # The map the daemon plans on: those obstacles and the close-range layer's, as counts likewise.
    planner: npt.NDArray[np.int64] | None = None


def obstacle_counts(classes: npt.NDArray[np.int8], hits: npt.NDArray[Any]) -> npt.NDArray[np.int64]:
    """A class map as a counter layer for Eq. 2: its obstacles, each its direct hits (≥ 1)."""
    return np.where(classes == CellClass.OBSTACLE, np.maximum(hits, 1), 0).astype(np.int64)


def grid_maps(
    runs: WorldRuns,
    spec: GridSpec,
    settings: EvalSettings,
    mapper: MapperConfig | None = None,
    *,
    glass_aware: bool = False,
) -> GridMaps:
    cfg = settings.config
    mcfg = mapper if mapper is not None else cfg.mapper
    win = room_window(runs.world, spec)
    raster = runs.world.rasterize(spec)
    base = build_map(runs.opaque, RawMapper, spec, mcfg, cfg.daemon)
    raw = build_map(runs.glass, RawMapper, spec, mcfg, cfg.daemon)
    alg = build_map(runs.glass, TransparentMapper, spec, mcfg, cfg.daemon)
    ga = planner = None
    if glass_aware:
        aware = build_map(runs.glass, GlassAwareMapper, spec, mcfg, cfg.daemon)
        classes = aware.classify()
        ga = obstacle_counts(classes, aware.hits)
        # What the daemon plans on: the same classes with the close-range layer's obstacles marked.
        build_close_range(runs.glass, spec, msgspec.structs.replace(cfg, mapper=mcfg)).mark(classes)
        planner = obstacle_counts(classes, aware.hits)
    return GridMaps(
        spec,
        win,
        Raster(raster.occupied[win].copy(), raster.glass[win].copy(), raster.panes[win].copy()),
        base.hits[win].copy(),
        raw.hits[win].copy(),
        alg.sdc[win].copy(),
        alg.stats["scans_moved"],
        None if ga is None else ga[win].copy(),
        None if planner is None else planner[win].copy(),
    )


@dataclass(frozen=True, slots=True)
class SweepPoint:
    threshold: float
    raw: MapScore
    algorithm: MapScore


@dataclass(frozen=True, slots=True)
class Spread:
    """Minimum, mean and maximum of a figure over the grid alignments."""

    low: float
    mean: float
    high: float

    @classmethod
    def of(cls, values: list[float]) -> Spread:
        return cls(min(values), sum(values) / len(values), max(values))

    def as_dict(self) -> dict[str, float]:
        return {"min": self.low, "mean": self.mean, "max": self.high}


@dataclass(frozen=True, slots=True)
class AlignmentSweep:
    """Eq. 2 and phantoms over grids shifted by fractions of a cell: where the walls and panes fall
    relative to the cell boundaries is an unknown of the paper's experiment."""

    offsets: tuple[tuple[float, float], ...]  # (x, y) shifts of the grid, in cells
    raw_error: Spread
    raw_error_truth: Spread
    raw_phantoms: Spread
    algorithm_error: Spread
    algorithm_error_truth: Spread
    algorithm_phantoms: Spread
    finding_holds: int  # alignments at which the paper's finding holds

    def as_dict(self) -> dict[str, Any]:
        return {
            "offsets_cells": [list(o) for o in self.offsets],
            "raw": {
                "error_rate": self.raw_error.as_dict(),
                "error_rate_truth": self.raw_error_truth.as_dict(),
                "phantoms": self.raw_phantoms.as_dict(),
            },
            "algorithm": {
                "error_rate": self.algorithm_error.as_dict(),
                "error_rate_truth": self.algorithm_error_truth.as_dict(),
                "phantoms": self.algorithm_phantoms.as_dict(),
            },
            "finding_holds": self.finding_holds,
        }


def finding(raw: MapScore, algorithm: MapScore) -> bool:
    """The paper's finding: the algorithm's error below the raw map's (against the paper-style baseline
    and against the truth), and at least 70 % fewer phantoms."""
    return (
        algorithm.error_rate < raw.error_rate
        and algorithm.error_rate_truth < raw.error_rate_truth
        and phantom_reduction(raw, algorithm) >= 0.7
    )


def phantom_reduction(raw: MapScore, algorithm: MapScore) -> float:
    """1 − algorithm phantoms / raw phantoms (NaN when the raw map has none)."""
    if raw.phantoms == 0:
        return math.nan
    return 1.0 - algorithm.phantoms / raw.phantoms


@dataclass(frozen=True, slots=True)
class WorldEval:
    """Every figure of one world: the maps scored against both baselines, and the sweeps."""

    world: str
    method: int
    drive: str
    scans: int
    scans_moved: int
    cells: int  # Eq. 2's n·m
    phantom_echo_share: float  # reported echoes from a reflected path, of all echoes (the laser knows)
    pose_error: PoseError  # of the poses the maps were built from (odometry's, or the matcher's)
    baseline_occupied: int
    baseline_error_truth: float  # Eq. 2 of the paper-style baseline against the truth (%)
    raw: MapScore
    algorithm: MapScore
    glass_aware: MapScore
    planner_map: MapScore  # the glass-aware map with the daemon's close-range layer: what it plans on
    sweep: tuple[SweepPoint, ...]
    baseline_sweep: tuple[SweepPoint, ...]  # the baseline's threshold varied, the result's at default
    alignment: AlignmentSweep | None
    maps: GridMaps
    baseline: BoolArray

    @property
    def paper(self) -> tuple[float, float] | None:
        return PAPER_TABLE3.get(self.world)

    @property
    def phantom_reduction(self) -> float:
        return phantom_reduction(self.raw, self.algorithm)

    @property
    def finding_holds(self) -> bool:
        return finding(self.raw, self.algorithm)

    def glass_aware_targets(self, score: MapScore | None = None) -> dict[str, bool]:
        """Issue 12's targets for the glass-aware map (or `score`, another map of it), each against the
        raw map of the same drive."""
        g, r = score or self.glass_aware, self.raw
        return {
            "pane_recall_0.9": g.pane_recall >= 0.9,
            "phantoms_90pct_fewer": (r.phantoms == 0 and g.phantoms == 0) or phantom_reduction(r, g) >= 0.9,
            "error_truth_half_of_raw": g.error_rate_truth <= 0.5 * r.error_rate_truth,
        }

    def as_dict(self) -> dict[str, Any]:
        paper = self.paper
        return {
            "method": self.method,
            "drive": self.drive,
            "scans": self.scans,
            "scans_moved": self.scans_moved,
            "cells": self.cells,
            "window": list(self.baseline.shape),
            "phantom_echo_share": self.phantom_echo_share,
            "pose_error": self.pose_error.as_dict(),
            "paper": None if paper is None else {"raw": paper[0], "algorithm": paper[1]},
            "baseline": {
                "occupied": self.baseline_occupied,
                "error_rate_truth": self.baseline_error_truth,
            },
            "raw": self.raw.as_dict(),
            "algorithm": self.algorithm.as_dict(),
            "glass_aware": self.glass_aware.as_dict(),
            "phantom_reduction": self.phantom_reduction,
            "glass_aware_phantom_reduction": phantom_reduction(self.raw, self.glass_aware),
            "glass_aware_targets": self.glass_aware_targets(),
            "planner_map": self.planner_map.as_dict(),
            "planner_map_targets": self.glass_aware_targets(self.planner_map),
            "finding_holds": self.finding_holds,
            "sweep": [
                {"threshold": p.threshold, "raw": p.raw.as_dict(), "algorithm": p.algorithm.as_dict()}
                for p in self.sweep
            ],
            "baseline_sweep": [
                {
                    "baseline_threshold": p.threshold,
                    "raw": p.raw.as_dict(),
                    "algorithm": p.algorithm.as_dict(),
                }
                for p in self.baseline_sweep
            ],
            "alignment": None if self.alignment is None else self.alignment.as_dict(),
        }


# Grid shifts of the alignment sweep, in cells: a 3 × 3 set of sub-cell offsets.
ALIGNMENT_OFFSETS: tuple[tuple[float, float], ...] = tuple(
    (fx, fy) for fy in (0.0, 1 / 3, 2 / 3) for fx in (0.0, 1 / 3, 2 / 3)
)


def shifted(spec: GridSpec, fx: float, fy: float) -> GridSpec:
    r = spec.resolution
    return GridSpec(r, spec.width, spec.height, spec.origin_x + fx * r, spec.origin_y + fy * r)


def scores_on(maps: GridMaps, settings: EvalSettings, baseline_threshold: float | None = None) -> SweepPoint:
    tb = settings.baseline_threshold if baseline_threshold is None else baseline_threshold
    base = metrics.binarise(maps.baseline_hits, tb)
    t = settings.threshold
    return SweepPoint(
        t, score_map(maps.raw_hits, base, maps.truth, t), score_map(maps.sdc, base, maps.truth, t)
    )


def alignment_sweep(runs: WorldRuns, spec: GridSpec, settings: EvalSettings) -> AlignmentSweep:
    points = [
        scores_on(grid_maps(runs, shifted(spec, fx, fy), settings), settings) for fx, fy in ALIGNMENT_OFFSETS
    ]
    return AlignmentSweep(
        offsets=ALIGNMENT_OFFSETS,
        raw_error=Spread.of([p.raw.error_rate for p in points]),
        raw_error_truth=Spread.of([p.raw.error_rate_truth for p in points]),
        raw_phantoms=Spread.of([float(p.raw.phantoms) for p in points]),
        algorithm_error=Spread.of([p.algorithm.error_rate for p in points]),
        algorithm_error_truth=Spread.of([p.algorithm.error_rate_truth for p in points]),
        algorithm_phantoms=Spread.of([float(p.algorithm.phantoms) for p in points]),
        finding_holds=sum(finding(p.raw, p.algorithm) for p in points),
    )


def evaluate_runs(runs: WorldRuns, settings: EvalSettings, *, alignment: bool = True) -> WorldEval:
    """Map the recorded drives with the raw mapper and the paper's mapper and score both."""
    spec = eval_grid(runs.world, settings.config.mapper.resolution_m)
    maps = grid_maps(runs, spec, settings, glass_aware=True)
    assert maps.glass_aware is not None and maps.planner is not None
    baseline = metrics.binarise(maps.baseline_hits, settings.baseline_threshold)
    t_main = settings.threshold

    def at(threshold: float) -> SweepPoint:
        return SweepPoint(
            threshold,
            score_map(maps.raw_hits, baseline, maps.truth, threshold),
            score_map(maps.sdc, baseline, maps.truth, threshold),
        )

    main = at(t_main)
    bsweep = tuple(
        SweepPoint(tb, p.raw, p.algorithm)
        for tb in settings.baseline_sweep
        for p in (scores_on(maps, settings, tb),)
    )
    return WorldEval(
        world=runs.world.name,
        method=runs.method,
        drive=runs.drive,
        scans=len(runs.glass),
        scans_moved=maps.scans_moved,
        cells=int(maps.raw_hits.size),
        phantom_echo_share=runs.glass.phantom_echoes / max(runs.glass.echoes, 1),
        pose_error=PoseError.of(runs.glass),
        baseline_occupied=int(np.count_nonzero(baseline)),
        baseline_error_truth=metrics.error_rate(baseline, maps.truth.occupied, 0.5),
        raw=main.raw,
        algorithm=main.algorithm,
        glass_aware=score_map(maps.glass_aware, baseline, maps.truth, t_main),
        planner_map=score_map(maps.planner, baseline, maps.truth, t_main),
        sweep=tuple(at(t) for t in settings.sweep),
        baseline_sweep=bsweep,
        alignment=alignment_sweep(runs, spec, settings) if alignment else None,
        maps=maps,
        baseline=baseline,
    )


def evaluate_world(world: World, settings: EvalSettings, *, alignment: bool = True) -> WorldEval:
    return evaluate_runs(simulate_world(world, settings), settings, alignment=alignment)


def with_mapper(settings: EvalSettings, **changes: Any) -> MapperConfig:
    """The settings' mapper config with some fields changed."""
    return msgspec.structs.replace(settings.config.mapper, **changes)
