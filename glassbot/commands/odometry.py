"""`--odometry TRANS ROT DRIFT`: the simulated robot's odometry error, as `demo` and `eval` take it."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported when the command runs: `--help` stays fast
    from glassbot.sim.robot import OdometryNoise

UNITS = "m/√m along the path, rad/√rad per turn, rad/√m of heading drift"


def add_argument(parser: argparse.ArgumentParser, help_text: str) -> None:
    parser.add_argument("--odometry", nargs=3, type=float, metavar=("TRANS", "ROT", "DRIFT"), help=help_text)


def noise_of(args: argparse.Namespace) -> OdometryNoise | None:
    """The `--odometry` given (None without it); ValueError when an error is negative."""
    from glassbot.sim.robot import OdometryNoise

    if args.odometry is None:
        return None
    noise = OdometryNoise(*args.odometry)
    if min(noise.trans, noise.rot, noise.drift) < 0:
        raise ValueError("--odometry: the errors are standard deviations, at least 0")
    return noise
