"""A device link: keep one device connected, reconnecting with capped backoff, and feed its stream.

The drivers fail fast and clearly (`DeviceLost`, `DeviceTimeout`, `ColaError`…); this is where the
retrying lives. While a link is down the daemon holds the robot still: it sees no fresh data.

Only device trouble is retried: the drivers' `DeviceError`s and what the OS says about a link
(`OSError`: refused, reset, unreachable, a serial port that vanished; `TimeoutError` is one). Any
other exception is a bug, in a driver or in the callback that takes the data: it is logged and
raised, the device is closed on the way out (the base's close() stops the robot), and the daemon
exits so that systemd restarts it, instead of reconnecting forever around the bug.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager
from typing import Generic, TypeVar

from glassbot import log
from glassbot.backoff import Backoff
from glassbot.errors import DeviceError

D = TypeVar("D")
T = TypeVar("T")

_log = log.get_logger(__name__)


class DeviceLink(Generic[D, T]):
    def __init__(
        self,
        name: str,
        open_device: Callable[[], AbstractAsyncContextManager[D]],
        stream: Callable[[D], AsyncIterator[T]],
        on_item: Callable[[T], None],
        backoff: Backoff,
    ) -> None:
        self.name = name
        self._open = open_device
        self._stream = stream
        self._on_item = on_item
        self._backoff = backoff
        self.device: D | None = None
        self.connects = 0
        self.failures = 0
        self.last_error: str | None = None
        self.down_since: float | None = time.monotonic()
        self.up = asyncio.Event()

    @property
    def connected(self) -> bool:
        return self.device is not None

    async def run(self) -> None:
        """Forever: connect, stream, and on any device error wait and reconnect."""
        with log.bind(device=self.name):
            while True:
                try:
                    async with self._open() as device:
                        self.device = device
                        self.connects += 1
                        self.down_since = None
                        self.up.set()
                        _log.info("device connected", connects=self.connects)
                        async for item in self._stream(device):
                            self._on_item(item)
                            self._backoff.reset()
                    raise ConnectionError("the data stream ended")
                except (DeviceError, OSError, EOFError) as err:  # device trouble: reconnect
                    self.failures += 1
                    self.last_error = f"{type(err).__name__}: {err}"
                    delay = self._backoff.next_delay()
                    _log.warning(
                        "device lost; reconnecting", error=self.last_error, retry_in_s=round(delay, 2)
                    )
                except Exception:
                    _log.exception("bug in the device link or its data callback: exiting")
                    raise
                finally:
                    if self.device is not None:
                        self.down_since = time.monotonic()
                    self.device = None
                    self.up.clear()
                await asyncio.sleep(delay)

    def status(self) -> dict[str, object]:
        return {
            "connected": self.connected,
            "connects": self.connects,
            "failures": self.failures,
            "last_error": self.last_error,
        }
