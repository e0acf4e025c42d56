"""`glassbot goto X Y [--wait]` (or `--goal NAME`), `glassbot status [--json]`, `glassbot stop`,
`glassbot map save PATH`, `glassbot pose set X Y THETA`.

They talk to the running daemon over its control socket. `map save` fetches the map (map.get) and
writes the files here, where the operator asked: the service's /tmp is private (PrivateTmp=yes).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

from glassbot import config
from glassbot.control_client import ControlClient, ControlError
from glassbot.control_socket import default_socket_path
from glassbot.jsonrpc import REFUSED


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    sock = argparse.ArgumentParser(add_help=False)
    sock.add_argument("--socket", metavar="PATH", help="the daemon's control socket")

    goto = sub.add_parser(
        "goto", parents=[common, sock], help="start a mission to (X, Y) metres or a named goal, map frame"
    )
    goto.add_argument("x", type=float, nargs="?")
    goto.add_argument("y", type=float, nargs="?")
    goto.add_argument("--goal", metavar="NAME", help="a goal of the daemon's goals file (daemon.goals_file)")
    goto.add_argument("--wait", action="store_true", help="follow the mission; exit 0 on success")
    goto.set_defaults(func=_goto_checked)

    pose = sub.add_parser("pose", help="the robot's pose in the map")
    psub = pose.add_subparsers(dest="pose_command", metavar="ACTION", required=True)
    pset = psub.add_parser(
        "set",
        parents=[common, sock],
        help="tell the daemon where the robot is (map frame); it searches around it against the map",
    )
    pset.add_argument("x", type=float, help="metres")
    pset.add_argument("y", type=float, help="metres")
    pset.add_argument("theta", type=float, help="heading in degrees, counter-clockwise from the map's x axis")
    pset.set_defaults(func=lambda a: _run(a, _pose_set))

    status = sub.add_parser("status", parents=[common, sock], help="the daemon's state")
    status.add_argument("--json", action="store_true", help="one JSON object")
    status.set_defaults(func=lambda a: _run(a, _status))

    stop = sub.add_parser("stop", parents=[common, sock], help="abort the mission; the robot stops")
    stop.set_defaults(func=lambda a: _run(a, _stop))

    m = sub.add_parser("map", help="the daemon's map")
    msub = m.add_subparsers(dest="map_command", metavar="ACTION", required=True)
    save = msub.add_parser("save", parents=[common, sock], help="write PATH.pgm/.yaml (ROS) and PATH.npz")
    save.add_argument("path", type=Path)
    save.set_defaults(func=lambda a: _run(a, _map_save))


def socket_path(args: argparse.Namespace) -> Path:
    if args.socket:
        return Path(args.socket)
    try:
        cfg, _ = config.load_effective(args.config)
    except config.ConfigError as err:
        print(f"warning: {err}; using the default socket path", file=sys.stderr)
        cfg = config.Config()
    return Path(cfg.daemon.socket_path) if cfg.daemon.socket_path else default_socket_path()


def _run(
    args: argparse.Namespace, action: Callable[[ControlClient, argparse.Namespace], Awaitable[int]]
) -> int:
    async def main() -> int:
        async with ControlClient(socket_path(args)) as client:
            return await action(client, args)

    try:
        return asyncio.run(main())
    except ControlError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1


def progress_line(status: dict[str, Any]) -> str:
    mission = status.get("mission") or {}
    left = mission.get("distance_left_m")
    parts = [f"{status.get('state', '?'):<9}"]
    parts.append(f"left {left:5.2f} m" if left is not None else "left    ? m")
    parts.append(f"replans {mission.get('replans', 0)}")
    parts.append(f"{mission.get('elapsed_s', 0.0):6.1f} s")
    if status.get("hold"):
        parts.append(f"held: {status['hold']}")
    return "  ".join(parts)


def _goto_checked(args: argparse.Namespace) -> int:
    named = args.goal is not None and args.x is None and args.y is None
    if not named and (args.goal is not None or args.x is None or args.y is None):
        print("error: goto takes X Y or --goal NAME", file=sys.stderr)
        return 2
    return _run(args, _goto)


async def _goto(client: ControlClient, args: argparse.Namespace) -> int:
    if args.goal is not None:
        started = await client.call("mission.start", goal=args.goal)
    else:
        started = await client.call("mission.start", x=args.x, y=args.y)
    mission_id = started["id"]
    x, y = started["goal"]
    named = f" ({args.goal})" if args.goal is not None else ""
    print(f"mission {mission_id} to ({x:g}, {y:g}){named} started")
    if not args.wait:
        return 0
    tty = sys.stdout.isatty()
    last = ""
    async for event in client.events():
        status = event.get("params", {})
        mission = status.get("mission") or {}
        if mission.get("id") != mission_id:
            print(f"\nmission {mission_id} was replaced by another", file=sys.stderr)
            return 1
        line = progress_line(status)
        if line != last:
            print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
            last = line
        state = mission.get("state")
        if state in ("succeeded", "failed", "aborted"):
            if tty:
                print()
            if state == "succeeded":
                print(
                    f"succeeded in {mission['elapsed_s']:.1f} s, {mission['driven_m']:.2f} m driven, "
                    f"{mission['replans']} replans"
                )
                return 0
            print(
                f"{state}: {mission.get('reason') or ''} {mission.get('detail') or ''}".rstrip(),
                file=sys.stderr,
            )
            return 1
    return 1


async def _status(client: ControlClient, args: argparse.Namespace) -> int:
    status = await client.call("status")
    if args.json:
        print(json.dumps(status))
        return 0
    print(progress_line(status))
    pose = status.get("pose")
    if pose:
        print(f"pose      x {pose['x']:.2f} m  y {pose['y']:.2f} m  θ {pose['theta']:.2f} rad")
    loc = status.get("localization")
    if loc:
        c = loc["correction"]
        score = "—" if loc["score"] is None else f"{loc['score']:.2f}"
        print(
            f"localization {loc['state']}, {'matched' if loc['matched'] else 'not matched'} (score {score}), "
            f"correction x {c['x']:+.3f} m  y {c['y']:+.3f} m  θ {math.degrees(c['theta']):+.2f}°"
        )
    for name in ("lidar", "base"):
        dev = status[name]
        state = "connected" if dev["connected"] else f"down ({dev.get('last_error') or 'not yet connected'})"
        print(f"{name:<9} {state}  reconnects {max(0, dev['connects'] - 1)}")
    return 0


async def _stop(client: ControlClient, args: argparse.Namespace) -> int:
    try:
        summary = await client.call("mission.abort")
    except ControlError as err:
        if err.code != REFUSED:
            raise  # the stop did not get through: that is no success
        print(f"{err}")  # nothing was running: the robot stands
        return 0
    print(f"mission {summary['id']} aborted; the robot is stopped")
    return 0


async def _pose_set(client: ControlClient, args: argparse.Namespace) -> int:
    result = await client.call("pose.set", x=args.x, y=args.y, theta=math.radians(args.theta))
    print(
        f"pose set to ({args.x:g}, {args.y:g}, {args.theta:g}°); the daemon searches around it: "
        f"{result['state']}"
    )
    return 0


async def _map_save(client: ControlClient, args: argparse.Namespace) -> int:
    from glassbot.mapper.mapfile import MapFileError
    from glassbot.mapsnapshot import MapSnapshot

    try:
        snapshot = MapSnapshot.from_wire(await client.call("map.get"))
    except MapFileError as err:
        raise ControlError(str(err)) from None
    try:
        written = await asyncio.to_thread(snapshot.write, args.path)
    except OSError as err:
        raise ControlError(f"cannot write the map: {err}") from None
    for path in written:
        print(path)
    return 0
