"""The shipped systemd unit verifies, and keeps the properties the operations doc promises."""

from __future__ import annotations

import configparser
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from glassbot import config
from glassbot.control import FD_RESERVE

ROOT = Path(__file__).resolve().parent.parent
UNIT = ROOT / "systemd" / "glassbot.service"


def _unit() -> configparser.ConfigParser:
    parser = configparser.ConfigParser(strict=False, interpolation=None)
    parser.optionxform = str  # type: ignore[assignment,method-assign]
    parser.read(UNIT)
    return parser


def test_unit_has_the_promised_settings() -> None:
    text = UNIT.read_text()
    svc = _unit()["Service"]
    assert svc["Type"] == "notify"
    assert svc["Restart"] == "on-failure"
    assert "WatchdogSec" in svc
    assert svc["User"] == "glassbot"
    assert svc["SupplementaryGroups"] == "dialout"
    assert svc["DevicePolicy"] == "closed"
    assert "DeviceAllow=/dev/ttyUSB0 rw" in text
    assert svc["ProtectSystem"] == "strict"
    for directory in ("RuntimeDirectory", "StateDirectory", "ConfigurationDirectory"):
        assert svc[directory] == "glassbot"
    assert "PrivateDevices" not in svc  # it would hide the serial port
    assert svc["UMask"] == "0027"  # the saved map is 0640: operators in the glassbot group read it


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze is not installed")
def test_systemd_analyze_verify(tmp_path: Path) -> None:
    # verify checks that ExecStart exists: point it at this environment's glassbot.
    exe = Path(sys.prefix) / "bin" / "glassbot"
    unit = tmp_path / "glassbot.service"
    unit.write_text(UNIT.read_text().replace("/opt/glassbot/venv/bin/glassbot", str(exe)))
    out = subprocess.run(
        ["systemd-analyze", "verify", "--man=no", str(unit)], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    assert "glassbot.service" not in out.stderr, out.stderr  # no warnings about our unit


def test_example_config_is_valid() -> None:
    cfg = config.load(ROOT / "systemd" / "glassbot.yaml")
    assert cfg.lidar.host == "192.168.0.1"


def test_the_control_socket_cap_fits_the_descriptor_limit() -> None:
    limit = int(_unit()["Service"]["LimitNOFILE"])
    assert config.DaemonConfig().control_max_connections + FD_RESERVE <= limit


def test_example_config_sets_only_the_defaults() -> None:
    """Installing the commented example must not change the robot (a stale margin_m of 0.05 m did:
    it took 7 cm of clearance away). Every key it sets is the built-in default."""
    import msgspec
    import yaml

    defaults = msgspec.to_builtins(config.Config())
    example = yaml.safe_load((ROOT / "systemd" / "glassbot.yaml").read_text())

    def differing(doc: dict[str, object], ref: dict[str, object], path: str) -> list[str]:
        out = []
        for key, value in doc.items():
            if isinstance(value, dict):
                out += differing(value, ref[key], f"{path}.{key}")
            elif value != ref[key]:
                out.append(f"{path}.{key}: {value!r}, default {ref[key]!r}")
        return out

    assert differing(example, defaults, "$") == []
