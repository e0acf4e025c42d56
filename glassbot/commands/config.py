"""`glassbot config check [PATH]`: validate a config file and print the config in force."""

from __future__ import annotations

import argparse
from typing import Any

from glassbot import config


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("config", help="inspect the configuration")
    csub = p.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    check = csub.add_parser(
        "check", parents=[common], help="validate a config file, print the effective config"
    )
    check.add_argument("path", nargs="?", help="file to check (default: the one the daemon would load)")
    check.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    explicit = args.path if args.path is not None else args.config
    cfg, source = config.load_effective(explicit)
    origin = str(source) if source is not None else "built-in defaults"
    print(f"# effective config (from {origin})")
    print(config.to_yaml(cfg), end="")
    return 0
