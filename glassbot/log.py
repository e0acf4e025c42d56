"""Logging, set up once per process.

On a terminal: structlog's console renderer. Otherwise (systemd, CI, pipes): one JSON object per
line, prefixed with the syslog priority ``<N>`` that journald strips and stores, so
``journalctl -u glassbot -p warning`` works. Standard-library loggers (asyncio, serial, numba) pass
through the same renderer. Context bound with :func:`bind` (mission id, device) rides on every line
logged inside it, including from tasks started inside it.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, TextIO

import structlog
from structlog.typing import EventDict, Processor, WrappedLogger

# syslog(3) priorities, as journald reads them from a "<N>" line prefix.
_PRIORITY = {"debug": 7, "info": 6, "warning": 4, "warn": 4, "error": 3, "exception": 3, "critical": 2}


class JournalJSONRenderer:
    """JSON lines with a ``<N>`` syslog priority prefix."""

    def __init__(self) -> None:
        self._json = structlog.processors.JSONRenderer(sort_keys=False)

    def __call__(self, logger: WrappedLogger, name: str, event_dict: EventDict) -> str:
        priority = _PRIORITY.get(str(event_dict.get("level", "info")).lower(), 6)
        rendered = self._json(logger, name, event_dict)
        text = rendered.decode() if isinstance(rendered, bytes) else rendered
        return f"<{priority}>{text}"


# Processors that also see every event that passes the level, from structlog and the standard library
# alike (the live view's /log channel adds one); they must not change the event or raise.
forwarders: list[Processor] = []


def _forward(logger: WrappedLogger, name: str, event_dict: EventDict) -> EventDict:
    for forward in forwarders:
        forward(logger, name, event_dict)
    return event_dict


def _shared_processors() -> list[Processor]:
    return [
        structlog.contextvars.merge_contextvars,
        structlog.stdlib.add_log_level,
        structlog.stdlib.add_logger_name,
        structlog.processors.TimeStamper(fmt="iso", utc=True),
        structlog.stdlib.ExtraAdder(),
        _forward,
    ]


def setup(level: str | int = "info", json: bool | None = None, stream: TextIO | None = None) -> None:
    """Configure structlog and the standard library's root logger; safe to call again (tests do)."""
    stream = stream if stream is not None else sys.stderr
    if json is None:
        json = not stream.isatty()
    renderer: Processor
    if json:
        renderer = JournalJSONRenderer()
        final: list[Processor] = [structlog.processors.format_exc_info, renderer]
    else:
        renderer = structlog.dev.ConsoleRenderer(colors=stream.isatty())
        final = [renderer]

    formatter = structlog.stdlib.ProcessorFormatter(
        foreign_pre_chain=_shared_processors(),
        processors=[structlog.stdlib.ProcessorFormatter.remove_processors_meta, *final],
    )
    handler = logging.StreamHandler(stream)
    handler.setFormatter(formatter)
    root = logging.getLogger()
    for old in list(root.handlers):
        root.removeHandler(old)
    root.addHandler(handler)
    numeric = logging.getLevelName(level.upper()) if isinstance(level, str) else level
    root.setLevel(numeric)

    structlog.configure(
        processors=[
            structlog.stdlib.filter_by_level,
            *_shared_processors(),
            structlog.processors.StackInfoRenderer(),
            structlog.stdlib.ProcessorFormatter.wrap_for_formatter,
        ],
        logger_factory=structlog.stdlib.LoggerFactory(),
        wrapper_class=structlog.stdlib.BoundLogger,
        cache_logger_on_first_use=False,
    )


def get_logger(name: str) -> structlog.stdlib.BoundLogger:
    logger: structlog.stdlib.BoundLogger = structlog.stdlib.get_logger(name)
    return logger


@contextmanager
def bind(**context: Any) -> Iterator[None]:
    """Bind context variables (e.g. ``mission=…``, ``device="lidar"``) for the enclosed work."""
    with structlog.contextvars.bound_contextvars(**context):
        yield
