"""`glassbot eval`: the paper's mapping experiment (section 6.2, Table 3) in the world simulation.

Pure orchestration: the drives, the maps and the scores come from `glassbot.evaluation`; this module
parses the arguments and prints the tables (or one JSON object), and writes the figures.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from glassbot import config
from glassbot.commands import odometry

if TYPE_CHECKING:  # the evaluation (numba kernels) is imported when `eval` runs: `--help` stays fast
    from glassbot.sim.laser import LaserParams

PAPER_WORLDS = ("env1", "env2", "env3")


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "eval",
        parents=[common],
        help="the paper's mapping experiment in simulation: Table 3 beside ours",
        description="Drive the simulated robot along the paper's mapping drives (section 6.2.1), build "
        "the raw-LRF map and the algorithm's map, and score both by Eq. 2 against the paper-style "
        "baseline (panes made opaque) and against the ground truth.",
    )
    p.add_argument(
        "--world",
        nargs="+",
        metavar="W",
        help="built-in world names or world files (default: env1 env2 env3)",
    )
    p.add_argument(
        "--recording",
        metavar="FILE.mcap",
        help="score the map of a recorded run (`demo --record`, replayed with its config unless "
        "--config) against the world it was driven in, --world W, instead of simulating drives",
    )
    p.add_argument("--method", type=int, choices=(1, 2), default=1, help="driving method of section 6.2.1")
    p.add_argument("--seed", type=int, default=None, help="laser seed (default: sim.seed of the config)")
    p.add_argument(
        "--threshold", type=float, default=0.0, help="Eq. 2: a result cell is 1 where its count > T (0)"
    )
    p.add_argument(
        "--baseline-threshold", type=float, default=0.0, help="the baseline: 1 where its hits > Tb (0)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object with every figure")
    p.add_argument("--render", metavar="DIR", help="write Figures 13-15-like PNGs (baseline, raw, algorithm)")
    p.add_argument("--readings", action="store_true", help="add the effect of each debatable reading")
    p.add_argument("--no-alignment", action="store_true", help="skip the sweep over grid alignments (faster)")
    p.add_argument(
        "--laser",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a laser-model parameter (glassbot.sim.laser.LaserParams), e.g. echo=strongest; "
        "the calibrated defaults are documented in docs/simulation.md",
    )
    odometry.add_argument(
        p,
        f"build the raw and the algorithm's maps from odometry with this error ({odometry.UNITS}), as "
        "the paper's robot did; default: true poses",
    )
    p.add_argument(
        "--match",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="correct the poses by scan-to-map matching, as the daemon does (default: on with --odometry, "
        "off with true poses)",
    )
    p.set_defaults(func=run)


def laser_params(changes: list[str]) -> LaserParams:
    """LaserParams with `KEY=VALUE` changes (values read as YAML scalars), validated."""
    import msgspec
    import yaml

    from glassbot.sim.laser import LaserParams

    fields = msgspec.to_builtins(LaserParams())
    for item in changes:
        key, sep, value = item.partition("=")
        if not sep or key not in fields:
            raise ValueError(f"expected KEY=VALUE with KEY one of {', '.join(fields)}; got {item!r}")
        fields[key] = yaml.safe_load(value)
    try:
        return msgspec.convert(fields, LaserParams)
    except msgspec.ValidationError as err:
        raise ValueError(config.explain(err)) from None


def run(args: argparse.Namespace) -> int:
    if args.recording is not None:
        return run_recording(args)
    from glassbot.evaluation import report
    from glassbot.evaluation.evaluate import EvalSettings
    from glassbot.evaluation.run import evaluate
    from glassbot.sim.render import RenderError
    from glassbot.sim.robot import OdometryNoise
    from glassbot.sim.world import World

    cfg, _ = config.load_effective(args.config)
    worlds = [World.load(w) for w in args.world or PAPER_WORLDS]
    try:
        laser = laser_params(args.laser)
    except ValueError as err:
        print(f"error: --laser: {err}", file=sys.stderr)
        return 2
    try:
        noise = odometry.noise_of(args) or OdometryNoise()
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    settings = EvalSettings(
        seed=cfg.sim.seed if args.seed is None else args.seed,
        method=args.method,
        threshold=args.threshold,
        baseline_threshold=args.baseline_threshold,
        laser=laser,
        odometry=noise,
        match=(args.odometry is not None) if args.match is None else args.match,
        config=cfg,
    )
    result = evaluate(worlds, settings, readings=args.readings, alignment=not args.no_alignment)
    if args.json:
        doc = report.as_json(settings, result.results, result.readings)
        print(json.dumps(doc, indent=1, allow_nan=False))
    else:
        print(report.text(settings, result.results, result.readings), end="")
    if args.render:
        from glassbot.evaluation.figures import render_maps

        out_dir = Path(args.render)
        out_dir.mkdir(parents=True, exist_ok=True)
        try:
            for world, runs, res in zip(worlds, result.runs, result.results, strict=True):
                path = render_maps(
                    out_dir / f"{res.world}-method{res.method}.png", world, res, runs.glass.trajectory
                )
                print(f"wrote {path}", file=sys.stderr if args.json else sys.stdout)
        except RenderError as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
    return 0


def run_recording(args: argparse.Namespace) -> int:
    from glassbot import replay
    from glassbot.commands.replay import replay_config
    from glassbot.daemon import warm_up
    from glassbot.evaluation import report
    from glassbot.evaluation.recording import score_in_world
    from glassbot.sim.world import World

    if not args.world or len(args.world) != 1:
        print("error: --recording needs the world it was recorded in: --world W", file=sys.stderr)
        return 2
    world = World.load(args.world[0])
    files = replay.recording_files([args.recording])
    cfg = replay_config(args.config, files)
    warm_up(cfg)
    r = replay.replay(files, cfg)
    if not r.stats.scans_mapped:
        print(f"error: {args.recording}: no scan could be mapped", file=sys.stderr)
        return 1
    score = score_in_world(
        r.pipeline.classes, r.pipeline.grid, world, candidates_blocked=cfg.planner.candidates_blocked
    )
    score["recording"] = {"files": [str(f) for f in files], **r.stats.as_dict()}
    if args.json:
        print(json.dumps(report._clean(score), indent=1, allow_nan=False))
        return 0
    print(
        f"{args.recording}: {r.stats.scans_mapped} scans mapped; the map against {world.name}'s ground truth "
        f"(glass counted as obstacle; obstacles = {score['obstacle_classes']}):\n"
        f"  Eq. 2 error {score['error_rate_truth']:.2f} % over {score['cells']} cells, precision "
        f"{score['precision']:.3f}, recall {score['recall']:.3f}, F1 {score['f1']:.3f}, "
        f"glass recall {score['glass_recall']:.3f}, phantoms {score['phantoms']}"
    )
    return 0
