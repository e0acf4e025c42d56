"""`glassbot base info|drive`: talk to the P3-DX directly (or to the emulator), for bring-up and checks.

`info` connects without powering the motors and prints what the robot says about itself. `drive`
powers them, drives at a fixed (clamped) speed for a while and stops; Ctrl-C (or SIGTERM) stops it at
once, exit code 130 (143), and any device trouble stops it too (the driver's doing), with the cause
on stderr and exit code 1.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import signal
import sys
import time
from typing import TYPE_CHECKING, Any

from glassbot import config
from glassbot.errors import DeviceError, GlassbotError

if TYPE_CHECKING:  # the driver is imported when a subcommand runs: `glassbot --help` stays fast
    from glassbot.drivers.aria_p3dx import P3dx
    from glassbot.types import Odometry

# After STOP the robot brakes (at TransDecel, 0.3-0.6 m/s² on a P3-DX): the final pose is read once
# it stands, or after this long.
SETTLE_TIMEOUT_S = 5.0


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("base", help="the Pioneer P3-DX: identity, odometry, a test drive")
    bsub = p.add_subparsers(dest="base_command", metavar="ACTION", required=True)

    port_help = "serial device or tcp://host:port (default: base.port of the config)"
    info = bsub.add_parser("info", parents=[common], help="identity, config, battery and odometry")
    info.add_argument("--port", metavar="P", help=port_help)
    info.add_argument("--json", action="store_true", help="one JSON object instead of text")
    info.set_defaults(func=run_info)

    drive = bsub.add_parser("drive", parents=[common], help="drive at a fixed speed, then stop")
    drive.add_argument("--port", metavar="P", help=port_help)
    drive.add_argument("--v", type=float, default=0.0, help="forward speed, m/s (clamped to base.max_v_m_s)")
    drive.add_argument("--omega", type=float, default=0.0, help="turn rate, rad/s, counter-clockwise")
    drive.add_argument("--seconds", type=float, default=2.0, help="how long to drive (default 2)")
    drive.set_defaults(func=run_drive)


def _base_config(args: argparse.Namespace) -> config.BaseConfig:
    cfg, _ = config.load_effective(args.config)
    return cfg.base


def _odometry_dict(odo: Odometry) -> dict[str, Any]:
    return {
        "x_m": round(odo.pose.x, 4),
        "y_m": round(odo.pose.y, 4),
        "theta_rad": round(odo.pose.theta, 4),
        "v_m_s": round(odo.v, 4),
        "omega_rad_s": round(odo.omega, 4),
        "stalled": odo.stalled,
        "bumpers": [i for i, b in enumerate(odo.bumpers) if b],
        "motors_enabled": odo.motors_enabled,
        "battery_v": round(odo.battery_v, 2),
    }


async def _first_odometry(base: P3dx) -> Odometry:
    async for odo in base.odometry():
        return odo
    raise DeviceError(f"P3-DX at {base.url}: the odometry stream ended")


async def _info(base_cfg: config.BaseConfig, port: str) -> dict[str, Any]:
    from glassbot.drivers.aria_p3dx import P3dx

    async with P3dx.from_config(base_cfg, url=port, enable_motors=False) as base:
        odo = await _first_odometry(base)
        assert base.identity is not None
        return {
            "port": port,
            "name": base.identity.name,
            "class": base.identity.robot_class,
            "subclass": base.identity.subclass,
            "dist_conv_mm": base.params.dist_conv,
            "baud": base.baud if not port.startswith("tcp://") else None,
            "sip_cycle_s": base.sip_cycle_s,
            "limits": {"max_v_m_s": base.max_v, "max_omega_rad_s": round(base.max_omega, 4)},
            "config": base.config.present() if base.config is not None else None,
            "odometry": _odometry_dict(odo),
        }


def _print_info(info: dict[str, Any]) -> None:
    cfg = info["config"] or {}
    odo = info["odometry"]
    print(f"robot     {info['name']} ({info['class']} {info['subclass']})", end="")
    if cfg:
        print(f", serial {cfg.get('serial_number', '?')}, firmware {cfg.get('firmware_version', '?')}")
    else:
        print(", no CONFIGpac")
    link = info["port"] + (f" at {info['baud']} baud" if info["baud"] else "")
    print(f"link      {link}, SIP every {info['sip_cycle_s'] * 1000:.0f} ms")
    lim = info["limits"]
    print(
        f"limits    v ≤ {lim['max_v_m_s']:.2f} m/s, ω ≤ {lim['max_omega_rad_s']:.2f} rad/s (config ∩ robot)"
    )
    if cfg:
        print(
            f"robot cfg trans max {cfg.get('trans_vel_max')} mm/s, accel {cfg.get('trans_accel')}"
            f"/decel {cfg.get('trans_decel')} mm/s², rot max {cfg.get('rot_vel_max')} °/s, "
            f"watchdog {cfg.get('watchdog')} ms, autobaud {cfg.get('autobaud')}"
        )
    print(f"battery   {odo['battery_v']:.1f} V")
    print(f"motors    {'enabled' if odo['motors_enabled'] else 'disabled'}")
    bumped = ", ".join(str(b) for b in odo["bumpers"]) or "none"
    print(
        f"odometry  x {odo['x_m']:.3f} m, y {odo['y_m']:.3f} m, θ {math.degrees(odo['theta_rad']):.1f}°, "
        f"v {odo['v_m_s']:.3f} m/s, ω {odo['omega_rad_s']:.3f} rad/s, "
        f"stalled {'yes' if odo['stalled'] else 'no'}, bumpers pressed: {bumped}"
    )


def run_info(args: argparse.Namespace) -> int:
    base_cfg = _base_config(args)
    port = args.port or base_cfg.port
    try:
        info = asyncio.run(_info(base_cfg, port))
    except DeviceError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        _print_info(info)
    return 0


def clamp_note(base: P3dx, v: float, omega: float) -> str:
    """Why the commanded speeds differ from those asked, if a limit did it (not ARCOS's rounding to
    1 mm/s and 1 °/s)."""
    over = [
        f"{name} {asked:g} > {limit:.3g} {unit}"
        for name, asked, limit, unit in (("v", v, base.max_v, "m/s"), ("ω", omega, base.max_omega, "rad/s"))
        if abs(asked) > limit
    ]
    return f" (clamped: {', '.join(over)})" if over else ""


async def _standstill(base: P3dx) -> Odometry | None:
    """The first odometry in which the robot stands, within SETTLE_TIMEOUT_S (else the last one)."""
    odo: Odometry | None = None
    with contextlib.suppress(TimeoutError):
        async with asyncio.timeout(SETTLE_TIMEOUT_S):
            async for odo in base.odometry():
                if odo.v == 0.0 and odo.omega == 0.0:
                    break
    return odo


class Stopped(GlassbotError):
    """The drive was stopped by a signal (`signum`): SIGINT (Ctrl-C) or SIGTERM (kill, systemd)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _stop_on_signals() -> list[int]:
    """SIGINT and SIGTERM cancel the running task, once; returns the list the signals go into.

    Installed here, not left to asyncio.run: a process started with SIGINT ignored (a background job
    of a script inherits that) would drive on through Ctrl-C, and SIGTERM would kill it without a
    STOP, leaving the robot to its firmware's watchdog."""
    loop = asyncio.get_running_loop()
    task = asyncio.current_task()
    assert task is not None
    received: list[int] = []

    def on_signal(signum: int) -> None:
        if not received:
            task.cancel()
        received.append(signum)

    for signum in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(signum, on_signal, signum)
    return received


async def _drive(base_cfg: config.BaseConfig, port: str, v: float, omega: float, seconds: float) -> None:
    received = _stop_on_signals()
    try:
        await _drive_for(base_cfg, port, v, omega, seconds)
    except asyncio.CancelledError:
        if received:
            raise Stopped(received[0]) from None
        raise


async def _drive_for(base_cfg: config.BaseConfig, port: str, v: float, omega: float, seconds: float) -> None:
    from glassbot.drivers.aria_p3dx import P3dx

    async with P3dx.from_config(base_cfg, url=port) as base:
        v_c, w_c = await base.set_velocity(v, omega)
        note = clamp_note(base, v, omega)
        print(f"driving v {v_c:.3f} m/s, ω {w_c:.3f} rad/s for {seconds:g} s{note}; Ctrl-C stops", flush=True)
        start = time.monotonic()
        last_print = start
        odo: Odometry | None = None
        try:
            async for odo in base.odometry():
                now = time.monotonic()
                if now - start >= seconds:
                    break
                await base.set_velocity(v, omega)
                if now - last_print >= 0.5:
                    last_print = now
                    print(
                        f"  t {now - start:4.1f} s  x {odo.pose.x:7.3f} m  y {odo.pose.y:7.3f} m  "
                        f"θ {math.degrees(odo.pose.theta):6.1f}°  v {odo.v:6.3f} m/s",
                        flush=True,
                    )
        finally:
            # Ctrl-C and SIGTERM land here too (they cancel us): stop first, then close() does the rest.
            if base.connected:
                await base.stop()
                print("stopped", flush=True)
        if odo is not None:
            odo = await _standstill(base) or odo
            still = "" if odo.v == 0.0 and odo.omega == 0.0 else f" (still moving at {odo.v:.3f} m/s)"
            print(
                f"final     x {odo.pose.x:.3f} m, y {odo.pose.y:.3f} m, "
                f"θ {math.degrees(odo.pose.theta):.1f}°{still}"
            )


def run_drive(args: argparse.Namespace) -> int:
    base_cfg = _base_config(args)
    if not (math.isfinite(args.v) and math.isfinite(args.omega)) or args.seconds < 0:
        print("error: --v and --omega must be finite and --seconds not negative", file=sys.stderr)
        return 2
    try:
        asyncio.run(_drive(base_cfg, args.port or base_cfg.port, args.v, args.omega, args.seconds))
    except DeviceError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except Stopped as stop:
        print(f"interrupted ({stop})", file=sys.stderr)
        return 128 + stop.signum  # as a shell reports a process the signal ended: 130, 143
    return 0
