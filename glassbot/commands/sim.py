"""`glassbot sim`: serve the emulated LMS100 and P3-DX over one simulated world, until Ctrl-C.

`--daemon-config PATH` writes the config that points `glassbot daemon --config PATH` (and `glassbot
goto --config PATH`) at it, with the control socket and the map in a directory beside PATH.
`glassbot sim --world W --render out.png` instead draws the world, a drive's path and one scan.
"""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
from typing import Any

from glassbot import config, fileio


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("sim", parents=[common], help="serve both emulated devices over a simulated world")
    p.add_argument(
        "--world",
        help="built-in name (env1, env2, env3, corridor, meeting_room) or a YAML file (default: sim.world)",
    )
    p.add_argument("--lidar-port", type=int, help="LMS100 TCP port (default: sim.lidar_port; 0 = any)")
    base = p.add_mutually_exclusive_group()
    base.add_argument("--base-pty", metavar="PATH", help="serve the P3-DX on a pty behind this symlink")
    base.add_argument(
        "--base-port", type=int, help="serve the P3-DX on this TCP port (default: sim.base_port)"
    )
    p.add_argument(
        "--lidar-settle",
        metavar="SECONDS",
        type=_settle_seconds,
        default=0.2,
        help="how long the LMS100 settles after a scan config change: 'real' is a real unit's 30 s "
        "(the driver waits through it); default 0.2, which `glassbot demo` uses too",
    )
    p.add_argument(
        "--base-serial",
        default=None,
        help="the P3-DX's CONFIGpac serial number (default: a real-style one; SIM: ARIA then takes "
        "the robot for MobileSim and does not connect its laser)",
    )
    p.add_argument("--rate", type=float, help="simulated seconds per real second (default: sim.rate)")
    p.add_argument(
        "--daemon-config",
        metavar="PATH",
        help="write a config for `glassbot daemon --config PATH` that drives this simulation "
        "(control socket and map in PATH's directory, e.g. out/sim.yaml -> out/sim/)",
    )
    p.add_argument("--seed", type=int, help="noise seed (default: sim.seed)")
    p.add_argument("--render", metavar="PNG", help="draw the world, a drive and one scan to PNG, then exit")
    p.add_argument("--drive", help="with --render: which of the world's drives (default: the first)")
    p.set_defaults(func=run)


def _settle_seconds(text: str) -> float:
    from glassbot.sim.lms100_emulator import REAL_SETTLE_DELAY_S

    if text == "real":
        return REAL_SETTLE_DELAY_S
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds or 'real', got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {text}")
    return value


def run(args: argparse.Namespace) -> int:
    from glassbot.sim.world import World

    cfg, _ = config.load_effective(args.config)
    world = World.load(args.world or cfg.sim.world)
    seed = cfg.sim.seed if args.seed is None else args.seed
    if args.render:
        return _render(args, world, cfg, seed)
    rate = cfg.sim.rate if args.rate is None else args.rate
    if rate <= 0:
        print("error: --rate must be positive", file=sys.stderr)
        return 2
    return asyncio.run(_serve(args, world, cfg, seed, rate))


async def _serve(args: argparse.Namespace, world: Any, cfg: config.Config, seed: int, rate: float) -> int:
    from glassbot.sim.p3dx_emulator import DEFAULT_SERIAL
    from glassbot.sim.runner import Simulation

    lidar_port = cfg.sim.lidar_port if args.lidar_port is None else args.lidar_port
    base_port = None if args.base_pty else (cfg.sim.base_port if args.base_port is None else args.base_port)
    sim = Simulation(
        world,
        rate=rate,
        seed=seed,
        mount=cfg.lidar.mount,
        robot=cfg.robot,
        lidar_port=lidar_port,
        base_pty=args.base_pty,
        base_port=base_port,
        lidar_settle_delay=args.lidar_settle,
        base_serial=args.base_serial or DEFAULT_SERIAL,
    )
    try:
        await sim.start()
    except OSError as err:
        print(
            f"error: cannot listen: {err} (is another simulator running? pick other ports)", file=sys.stderr
        )
        return 1
    eps = sim.endpoints
    print(
        f"world {world.name}: lidar at {eps.lidar_host}:{eps.lidar_port}, base at {eps.base_url}, "
        f"rate {rate:g}x, lidar settles {args.lidar_settle:g} s after a config change. Ctrl-C stops.",
        flush=True,
    )
    try:
        print(_daemon_hint(args, cfg, sim), flush=True)
    except OSError as err:
        await sim.close()
        print(f"error: cannot write --daemon-config {args.daemon_config}: {err}", file=sys.stderr)
        return 1
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):  # Ctrl-C, and `kill` or systemd alike
        loop.add_signal_handler(sig, stop.set)
    try:
        await stop.wait()
    finally:
        await sim.close()
        print(f"stopped: {sim.collisions} collisions, {sim.trail.length():.2f} m driven", flush=True)
    return 0


def _daemon_hint(args: argparse.Namespace, cfg: config.Config, sim: Any) -> str:
    """How to run the daemon against this simulation (after writing its config, with --daemon-config)."""
    goals = [(name, *sim.world_to_odometry(g.x, g.y)) for name, g in sim.world.goals.items()]
    where = ", ".join(f"{name} ({x:.2f}, {y:.2f})" for name, x, y in goals) or "none"
    if not args.daemon_config:
        return (
            "  to drive it: add --daemon-config PATH, then `glassbot daemon --config PATH`; "
            f"goals in the map frame: {where}"
        )
    _write_daemon_config(args.daemon_config, cfg, sim)
    x, y = (f"{goals[0][1]:.2f}", f"{goals[0][2]:.2f}") if goals else ("X", "Y")
    return (
        f"  wrote {args.daemon_config}; in another shell:\n"
        f"    glassbot daemon --config {args.daemon_config}\n"
        f"    glassbot goto --config {args.daemon_config} {x} {y} --wait\n"
        f"  goals in the map frame (the robot's start is the origin): {where}"
    )


def _write_daemon_config(name: str, cfg: config.Config, sim: Any) -> None:
    """The effective config pointed at this simulation; socket and map in PATH without its suffix."""
    from pathlib import Path

    from glassbot.sim.runner import Endpoints, daemon_config

    path = Path(name).absolute()
    eps = sim.endpoints
    if not eps.base_url.startswith("tcp://"):  # a pty symlink: make it absolute for any working dir
        eps = Endpoints(eps.lidar_host, eps.lidar_port, str(Path(eps.base_url).absolute()))
    header = (
        f"# Written by `glassbot sim --world {sim.world.name}`: points the daemon at that simulation.\n"
        f"# glassbot daemon --config {name}\n"
    )
    fileio.atomic_write_text(path, header + config.to_yaml(daemon_config(cfg, eps, path.with_suffix(""))))


def _render(args: argparse.Namespace, world: Any, cfg: config.Config, seed: int) -> int:
    import numpy as np

    from glassbot.mapper.geometry import sensor_pose
    from glassbot.sim.laser import LaserModel
    from glassbot.sim.render import RenderError, render

    names = list(world.drives)
    name = args.drive or (names[0] if names else None)
    if name is not None and name not in world.drives:
        print(
            f"error: world {world.name} has no drive {name!r}; it has: {', '.join(names) or 'none'}",
            file=sys.stderr,
        )
        return 2
    trajectory = world.trajectory(name) if name is not None else None
    pose = trajectory.pose(len(trajectory) // 2) if trajectory is not None else world.start
    scan = LaserModel(np.random.default_rng(seed)).scan(world, sensor_pose(pose, cfg.lidar.mount))
    try:
        out = render(
            args.render,
            world,
            trajectory=trajectory,
            scan=scan,
            title=f"{world.name}: drive {name or '-'}, one scan mid-way",
        )
    except RenderError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(out)
    return 0
