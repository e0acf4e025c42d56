"""`glassbot replay`: map a recording again offline, through the daemon's codecs and mapper."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from glassbot import config

if TYPE_CHECKING:
    from glassbot.replay import ReplayStats


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "replay",
        parents=[common],
        help="map a recording (glassbot MCAP or ROS 2 bag) again, offline",
        description="Feed a recording through the daemon's codecs, pose buffer and mapper and write the "
        "map files. A glassbot recording (`daemon --record`, `demo --record`) is replayed as the daemon "
        "ran, with the config it was recorded with unless --config names another: the same config gives "
        "the same map. A ROS 2 bag in MCAP is mapped from its sensor_msgs/LaserScan and "
        "nav_msgs/Odometry topics (the laser mount from /tf_static, else lidar.mount of the config).",
    )
    p.add_argument(
        "recording", nargs="+", metavar="FILE.mcap", help="files, or a directory of them, in order"
    )
    p.add_argument("--out", default="out/replay", help="where the map files go (default: out/replay)")
    p.add_argument("--render", action="store_true", help="also draw the map and the path to map.png")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def replay_config(explicit: str | None, files: list[Path]) -> config.Config:
    """--config, else the recording's own config, else the usual look-up."""
    from glassbot.replay import recorded_config

    if explicit is not None:
        return config.load(explicit)
    recorded = recorded_config(files)
    return recorded if recorded is not None else config.load_effective(None)[0]


def run(args: argparse.Namespace) -> int:
    try:
        from glassbot import replay
    except ImportError as err:
        from glassbot.viz.hooks import INSTALL_HINT

        print(f"error: glassbot replay needs the package {err.name}: {INSTALL_HINT}", file=sys.stderr)
        return 2
    from glassbot.daemon import warm_up

    files = replay.recording_files(args.recording)
    cfg = replay_config(args.config, files)
    warm_up(cfg)
    r = replay.replay(files, cfg)
    s = r.stats
    title = f"{files[0].name}: {s.scans_mapped} scans"
    written = replay.save(r, Path(args.out), render=args.render, title=title) if s.scans_mapped else []
    summary = {**s.as_dict(), "files": [str(f) for f in files], "written": [str(w) for w in written]}
    if args.json:
        print(json.dumps(summary))
    else:
        print(text(s, files, written), end="")
    if not s.scans_mapped:
        print("error: no scan could be mapped (no scans, or no odometry near them)", file=sys.stderr)
        return 1
    return 0


def text(s: ReplayStats, files: list[Path], written: list[Path]) -> str:
    first, last = s.first_stamp, s.last_stamp
    span = f", {last - first:.1f} s" if first is not None and last is not None else ""
    kind = {"glassbot": "glassbot recording", "ros2": "ROS 2 bag"}.get(s.source, "no known channels")
    lines = [
        f"replayed {', '.join(f.name for f in files)} ({kind}): {s.scans_mapped} of {s.scans_decoded} "
        f"scans mapped, {s.odometry_taken} odometry readings{span}"
    ]
    if s.source == "glassbot":
        off = s.mismatches + s.steps_unmatched + s.odometry_unmatched
        lines.append(
            "  as the daemon ran: every scan and pose matches the recording"
            if off == 0
            else f"  differs from the daemon: {s.mismatches} poses, {s.steps_unmatched} scans and "
            f"{s.odometry_unmatched} odometry readings not found (another config, or a file that starts "
            "mid-run)"
        )
    if s.restamped:
        lines.append(
            f"  {s.restamped} scans stamped as the daemon did (the file starts inside a laser session)"
        )
    if s.scans_unplaced:
        lines.append(f"  {s.scans_unplaced} scans had no odometry near their stamp (not mapped)")
    lines += [f"  the recording ends early, replayed up to the cut: {c}" for c in s.cut]
    lines += [f"  {w}" for w in written]
    return "\n".join(lines) + "\n"
