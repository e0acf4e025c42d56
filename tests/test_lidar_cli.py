"""`glassbot lidar info|scan` against an emulator running in another thread (the CLI runs its own loop)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from glassbot.cli import main
from glassbot.sim.clock import SimClock
from glassbot.sim.lms100_emulator import Lms100Emulator
from glassbot.sim.scan_source import FixedScanSource


@contextlib.contextmanager
def emulator_in_thread(**kw: Any) -> Iterator[Lms100Emulator]:
    loop = asyncio.new_event_loop()
    ready = threading.Event()
    emulator = Lms100Emulator(
        FixedScanSource(radius=1.5), SimClock(), prep_delay=0.05, settle_delay=0.05, **kw
    )

    def run() -> None:
        asyncio.set_event_loop(loop)
        loop.run_until_complete(emulator.start())
        ready.set()
        loop.run_forever()
        loop.run_until_complete(emulator.close())
        loop.close()

    thread = threading.Thread(target=run, name="lms100-emulator", daemon=True)
    thread.start()
    assert ready.wait(5.0), "the emulator did not start"
    try:
        yield emulator
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5.0)


@pytest.fixture(autouse=True)
def _no_system_config(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    config = tmp_path / "glassbot.yaml"
    config.write_text("lidar:\n  connect_timeout_s: 2.0\n  request_timeout_s: 2.0\n  ready_timeout_s: 5.0\n")
    monkeypatch.setenv("GLASSBOT_CONFIG", str(config))


def test_lidar_info(capsys: pytest.CaptureFixture[str]) -> None:
    with emulator_in_thread() as emu:
        code = main(["lidar", "info", "--host", "127.0.0.1", "--port", str(emu.port), "--log-level", "error"])
    out = capsys.readouterr().out
    assert code == 0
    assert "LMS10x_FieldEval V1.36-21.10.2010" in out
    assert "firmware     V1.80" in out and "serial       18089338" in out
    assert "scan config  50 Hz, 0.5°, -45° … 225° (541 beams)" in out
    assert "7 (ready for measurement), device ready, temperature ok" in out


def test_lidar_scan_json(capsys: pytest.CaptureFixture[str]) -> None:
    with emulator_in_thread() as emu:
        argv = ["lidar", "scan", "--host", "127.0.0.1", "--port", str(emu.port), "--count", "3", "--json"]
        code = main([*argv, "--log-level", "error"])
    lines = capsys.readouterr().out.splitlines()
    assert code == 0 and len(lines) == 3
    scans = [json.loads(line) for line in lines]
    for s in scans:
        assert (s["beams"], s["valid"], s["nearest_m"]) == (1081, 1081, 1.5)
        assert s["rate_hz"] > 0 and s["device_status"] == 0
    assert [s["scan_counter"] - scans[0]["scan_counter"] for s in scans] == [0, 1, 2]


def test_lidar_scan_text(capsys: pytest.CaptureFixture[str]) -> None:
    with emulator_in_thread() as emu:
        code = main(["lidar", "scan", "--host", "127.0.0.1", "--port", str(emu.port), "--count", "2"])
        assert emu.measuring  # left measuring, for a daemon that may share the unit
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    assert out[0].endswith("25 Hz, 0.25°, -45° … 225° (1081 beams)")
    assert all("valid 1081/1081  nearest 1.500 m at -135.00°" in line for line in out[1:3])
    assert out[3] == "2 scans; dropped 0, missed 0, malformed 0"


def test_a_scanner_that_is_not_there_is_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = main(["lidar", "info", "--host", "127.0.0.1", "--port", str(port), "--log-level", "error"])
    assert code == 1
    assert f"error: LMS100 at 127.0.0.1:{port}: cannot connect" in capsys.readouterr().err


def test_a_bad_config_is_exit_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("lidar:\n  port: many\n")
    assert main(["lidar", "info", "--config", str(bad)]) == 2
    assert "$.lidar.port" in capsys.readouterr().err


def test_lidar_is_listed_in_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "lidar" in capsys.readouterr().out
