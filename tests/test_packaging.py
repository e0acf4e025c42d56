"""What a release and an install rely on: the licence, the metadata, the pinned dev tools, and the
install steps of docs/operations.md matching the systemd unit."""

from __future__ import annotations

import configparser
import importlib.metadata
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_the_licence_is_mit_as_the_metadata_says() -> None:
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the glassbot developers" in text
    project = PYPROJECT["project"]
    assert project["license"] == "MIT"  # an SPDX expression, not the deprecated {text = ...} table
    assert project["license-files"] == ["LICENSE"]
    assert any(r.startswith("setuptools>=77") for r in PYPROJECT["build-system"]["requires"])
    assert importlib.metadata.metadata("glassbot")["License-Expression"] == "MIT"


def test_the_linter_and_type_checker_are_pinned_to_what_is_installed() -> None:
    """A new ruff or mypy release must not turn `make test` red: the dev extra pins them exactly."""
    pins = dict(
        re.fullmatch(r"([A-Za-z0-9_.-]+)==(\S+)", req).groups()  # type: ignore[union-attr]
        for req in PYPROJECT["project"]["optional-dependencies"]["dev"]
        if "==" in req
    )
    for tool in ("ruff", "mypy", "types-PyYAML", "types-pyserial"):
        assert tool in pins, f"{tool} is not pinned with =="
        assert importlib.metadata.version(tool) == pins[tool], f"{tool}: installed differs from the pin"


def test_the_documented_install_is_what_the_unit_runs_and_puts_glassbot_on_path() -> None:
    unit = configparser.ConfigParser(strict=False, interpolation=None)
    unit.read(ROOT / "systemd" / "glassbot.service")
    exe = unit["Service"]["ExecStart"].split()[0]
    ops = (ROOT / "docs" / "operations.md").read_text()
    venv = str(Path(exe).parent.parent)
    assert f"python3 -m venv {venv}" in ops and f"{venv}/bin/pip install" in ops
    # `sudo glassbot ...` and an operator's `glassbot goto` need it on PATH.
    assert f"ln -sf {exe} /usr/local/bin/glassbot" in ops
    assert "sudo glassbot config check" in ops
