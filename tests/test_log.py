"""Both log renderings: JSON lines with journald priorities, and the console renderer."""

from __future__ import annotations

import io
import json
import logging

from glassbot import log


def _lines(stream: io.StringIO) -> list[str]:
    return [line for line in stream.getvalue().splitlines() if line]


def test_json_lines_carry_journald_priority_and_context() -> None:
    stream = io.StringIO()
    log.setup(level="debug", json=True, stream=stream)
    logger = log.get_logger("glassbot.test")
    with log.bind(mission="m-42", device="lidar"):
        logger.warning("scan gap", missing=3)
    logger.info("plain")
    logger.debug("detail")
    logger.error("broken")
    lines = _lines(stream)
    assert [line[:3] for line in lines] == ["<4>", "<6>", "<7>", "<3>"]
    first = json.loads(lines[0][3:])
    assert first["event"] == "scan gap"
    assert first["missing"] == 3
    assert first["mission"] == "m-42"
    assert first["device"] == "lidar"
    assert first["level"] == "warning"
    assert first["logger"] == "glassbot.test"
    assert "timestamp" in first
    assert "mission" not in json.loads(lines[1][3:])


def test_stdlib_loggers_use_the_same_renderer() -> None:
    stream = io.StringIO()
    log.setup(level="info", json=True, stream=stream)
    with log.bind(device="base"):
        logging.getLogger("serial").warning("port vanished: %s", "/dev/ttyUSB0")
    (line,) = _lines(stream)
    assert line.startswith("<4>")
    record = json.loads(line[3:])
    assert record["event"] == "port vanished: /dev/ttyUSB0"
    assert record["logger"] == "serial"
    assert record["device"] == "base"


def test_exceptions_are_rendered_in_json() -> None:
    stream = io.StringIO()
    log.setup(level="info", json=True, stream=stream)
    try:
        raise RuntimeError("cable pulled")
    except RuntimeError:
        log.get_logger("glassbot.test").exception("device lost")
    record = json.loads(_lines(stream)[0][3:])
    assert "cable pulled" in record["exception"]


def test_console_renderer_is_human_readable() -> None:
    stream = io.StringIO()
    log.setup(level="info", json=False, stream=stream)
    log.get_logger("glassbot.test").info("mission started", goal="3.0,1.5")
    (line,) = _lines(stream)
    assert not line.startswith("<")
    assert "mission started" in line
    assert "goal=3.0,1.5" in line


def test_level_filters() -> None:
    stream = io.StringIO()
    log.setup(level="warning", json=True, stream=stream)
    logger = log.get_logger("glassbot.test")
    logger.info("hidden")
    logger.warning("shown")
    assert len(_lines(stream)) == 1
