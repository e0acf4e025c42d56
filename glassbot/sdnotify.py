"""sd_notify(3) without libsystemd: READY=1, WATCHDOG=1, STATUS=…, STOPPING=1 to $NOTIFY_SOCKET.

Outside systemd (no $NOTIFY_SOCKET) every call is a no-op, so the daemon runs the same in a
terminal, in tests and under `Type=notify`.

The watchdog stands for the mission loop, not for the devices: `keep_alive` pings while the loop's
`Heartbeat` is recent, so a daemon that holds the robot through a laser's 30 s reboot is left
alone (it reconnects by itself), and one whose loop is stuck is restarted by systemd.
"""

from __future__ import annotations

import asyncio
import os
import socket
import time

from glassbot import log

_log = log.get_logger(__name__)


class Notifier:
    def __init__(self, address: str | None = None) -> None:
        address = address if address is not None else os.environ.get("NOTIFY_SOCKET")
        self._address: str | None = None
        self._sock: socket.socket | None = None
        if address:
            # A leading "@" names a socket in the abstract namespace.
            self._address = "\0" + address[1:] if address.startswith("@") else address
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
            self._sock.setblocking(False)

    @property
    def enabled(self) -> bool:
        return self._sock is not None

    @staticmethod
    def watchdog_interval() -> float | None:
        """Seconds between WATCHDOG=1 pings: half of WatchdogSec, or None when no watchdog is set."""
        usec = os.environ.get("WATCHDOG_USEC")
        pid = os.environ.get("WATCHDOG_PID")
        if not usec or (pid and pid != str(os.getpid())):
            return None
        try:
            return int(usec) / 2e6
        except ValueError:
            return None

    def notify(self, **fields: str | int) -> None:
        """Send e.g. ``notify(READY=1, STATUS="driving")``; failures are logged, never raised."""
        if self._sock is None or self._address is None:
            return
        message = "\n".join(f"{k}={v}" for k, v in fields.items()).encode()
        try:
            self._sock.sendto(message, self._address)
        except OSError as err:
            _log.warning("sd_notify failed", error=str(err))

    def ready(self, status: str) -> None:
        self.notify(READY=1, STATUS=status)

    def watchdog(self) -> None:
        self.notify(WATCHDOG=1)

    def status(self, status: str) -> None:
        self.notify(STATUS=status)

    def stopping(self) -> None:
        self.notify(STOPPING=1)

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class Heartbeat:
    """When a loop last went round (host monotonic seconds): the loop calls `beat()` each time."""

    def __init__(self) -> None:
        self.last = time.monotonic()

    def beat(self) -> None:
        self.last = time.monotonic()

    def age(self) -> float:
        return time.monotonic() - self.last


async def keep_alive(notifier: Notifier, heartbeat: Heartbeat, interval: float) -> None:
    """WATCHDOG=1 every `interval` (half of WatchdogSec) while the heartbeat is younger than
    WatchdogSec: a loop stuck that long gets no more pings, and systemd restarts the daemon at most
    WatchdogSec later."""
    while True:
        if heartbeat.age() < 2 * interval:
            notifier.watchdog()
        await asyncio.sleep(interval)
