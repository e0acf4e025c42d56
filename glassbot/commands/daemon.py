"""`glassbot daemon`: run the mission loop in the foreground (systemd runs exactly this)."""

from __future__ import annotations

import argparse
import asyncio
from typing import Any

from glassbot import config


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("daemon", parents=[common], help="run the navigation daemon in the foreground")
    p.add_argument(
        "--socket",
        metavar="PATH",
        help="control socket (default: daemon.socket_path, "
        "$RUNTIME_DIRECTORY/control.sock, /run/glassbot/control.sock)",
    )
    p.add_argument(
        "--state-dir",
        metavar="DIR",
        help="where the map is saved (default: $STATE_DIRECTORY, /var/lib/glassbot)",
    )
    p.add_argument(
        "--map",
        metavar="PATH",
        help="start on a map saved by `glassbot map save` (PATH, PATH.yaml or PATH.npz; default: daemon.map, "
        "else a new map)",
    )
    p.add_argument(
        "--record",
        metavar="DIR",
        help="record the channels and the raw device bytes to MCAP files in DIR (default: viz.record.path)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    import msgspec

    from glassbot.daemon import Daemon, warm_up
    from glassbot.mapper.mapfile import MapFileError
    from glassbot.viz import with_viz

    cfg = with_viz(config.load_effective(args.config)[0], None, args.record)
    if args.map:
        cfg = msgspec.structs.replace(cfg, daemon=msgspec.structs.replace(cfg.daemon, map=args.map))
    warm_up(cfg)
    try:
        daemon = Daemon(
            cfg,
            socket_path=Path(args.socket) if args.socket else None,
            state_dir=Path(args.state_dir) if args.state_dir else None,
        )
    except MapFileError as err:
        print(f"error: the map to start on: {err}", file=sys.stderr)
        return 2
    asyncio.run(daemon.run())
    return 0
