"""The `glassbot` command line. Each subcommand lives in `glassbot/commands/<name>.py`.

Exit codes: 0 success, 1 the thing asked for failed (a mission, a device), 2 a usage or config error.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from glassbot import __version__, config, log
from glassbot.errors import SetupError

# Each module defines `register(subparsers, common)`; the order is the order of `glassbot --help`.
COMMAND_MODULES: tuple[str, ...] = (
    "glassbot.commands.config",
    "glassbot.commands.lidar",
    "glassbot.commands.base",
    "glassbot.commands.sim",
    "glassbot.commands.daemon",
    "glassbot.commands.mission",
    "glassbot.commands.demo",
    "glassbot.commands.eval",
    "glassbot.commands.replay",
)

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2


def common_options() -> argparse.ArgumentParser:
    """Options every subcommand takes, so they may follow the subcommand's name."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--config",
        metavar="PATH",
        help="config file (default: $GLASSBOT_CONFIG, then "
        "/etc/glassbot/glassbot.yaml, then built-in defaults)",
    )
    # No default here: a subcommand may set its own `default_log_level` (info otherwise).
    common.add_argument("--log-level", choices=["debug", "info", "warning", "error"])
    common.add_argument(
        "--log-json",
        action="store_true",
        default=None,
        help="JSON log lines with journald priorities (default when not on a terminal)",
    )
    return common


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="glassbot",
        description="Navigation for a Pioneer P3-DX with a SICK LMS100 in buildings with glass walls.",
    )
    parser.add_argument("--version", action="version", version=f"glassbot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    common = common_options()
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub, common)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    log.setup(level=args.log_level or getattr(args, "default_log_level", "info"), json=args.log_json)
    try:
        code: int = args.func(args)
    except (config.ConfigError, SetupError) as err:  # a config or world file, or the host, to fix
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return code
