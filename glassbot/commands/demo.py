"""`glassbot demo`: the simulator, the daemon and a mission past the glass, in one command."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
from pathlib import Path
from typing import Any

from glassbot import config
from glassbot.commands import odometry


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("demo", parents=[common], help="simulate a mission past the glass, end to end")
    p.add_argument("--world", default="env1", help="built-in world or YAML file (default: env1)")
    p.add_argument("--goal", help="a named goal of the world (default: its first)")
    p.add_argument("--out", default="out/demo", help="where the map and its picture go (default: out/demo)")
    p.add_argument("--rate", type=float, default=1.0, help="simulated seconds per real second (default: 1)")
    p.add_argument("--seed", type=int, default=0)
    odometry.add_argument(
        p, f"the simulated robot's odometry error ({odometry.UNITS}), e.g. 0.02 0.05 0.02; default: exact"
    )
    p.add_argument("--timeout", type=float, default=300.0, help="mission timeout, seconds (default: 300)")
    p.add_argument(
        "--json",
        action="store_true",
        help="print only the summary, as one JSON object, on stdout (the human lines go to stderr)",
    )
    p.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=8765,
        metavar="PORT",
        help="watch it live in Foxglove at ws://127.0.0.1:PORT (default port 8765)",
    )
    p.add_argument("--record", metavar="FILE.mcap", help="record the channels and the raw device bytes")
    # The progress line and the summary are the demo's output; the daemon's info lines would bury them.
    # (Not `log_level=`: the option's action is shared by every subcommand through `parents`.)
    p.set_defaults(func=run, default_log_level="warning")


def run(args: argparse.Namespace) -> int:
    from glassbot.commands.mission import progress_line
    from glassbot.daemon import warm_up
    from glassbot.demo import demo
    from glassbot.sim.world import World
    from glassbot.viz import with_viz

    cfg = with_viz(config.load_effective(args.config)[0], args.foxglove, args.record)
    world = World.load(args.world)
    try:
        noise = odometry.noise_of(args)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.goal is not None and args.goal not in world.goals:
        print(
            f"error: world {world.name} has no goal {args.goal!r}; it has: {', '.join(world.goals)}",
            file=sys.stderr,
        )
        return 2
    if not world.goals:
        print(f"error: world {world.name} names no goals; add one under `goals:`", file=sys.stderr)
        return 2
    # With --json, stdout is the JSON alone (for jq and scripts); what a person reads goes to stderr.
    human = sys.stderr if args.json else sys.stdout
    print(
        f"compiling kernels, starting the simulator ({world.name}) and the daemon ...", file=human, flush=True
    )
    if args.foxglove is not None:
        fx = cfg.viz.foxglove
        where = f"ws://{fx.host}:{fx.port}"
        print(f"live view: {where} (Foxglove: Open connection, Foxglove WebSocket)", file=human, flush=True)
    warm_up(cfg)
    tty = sys.stdout.isatty()
    last = [""]

    def show(status: dict[str, Any]) -> None:
        line = progress_line(status)
        if line != last[0]:
            print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
            last[0] = line

    result = asyncio.run(
        demo(
            cfg,
            world,
            args.goal,
            Path(args.out),
            rate=args.rate,
            seed=args.seed,
            odometry=noise,
            timeout_s=args.timeout,
            on_status=None if args.json else show,
        )
    )
    if tty and not args.json:
        print()
    print(
        f"{result.result}{': ' + str(result.reason) if result.reason else ''} in {result.duration_s:.1f} s; "
        f"driven {result.path_length_m:.2f} m, {result.replans} replans, {result.collisions} collisions",
        file=human,
    )
    if result.pose_error_m is not None and result.heading_error_deg is not None:
        print(
            f"final pose estimate {result.pose_error_m * 100:.1f} cm and {result.heading_error_deg:.2f}° "
            "from the true pose",
            file=human,
        )
    for f in [*result.map_files, *([result.picture] if result.picture else []), *result.recording]:
        print(f"  {f}", file=human)
    if args.json:
        print(json.dumps(result.summary()), flush=True)
    return 0 if result.result == "succeeded" and result.collisions == 0 else 1
