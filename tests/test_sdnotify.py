from __future__ import annotations

import asyncio
import socket
from pathlib import Path

import pytest

from glassbot.sdnotify import Heartbeat, Notifier, keep_alive
from tests.fakes.poll import eventually


def test_sends_datagrams_to_notify_socket(tmp_path: Path) -> None:
    path = tmp_path / "notify"
    sink = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sink.bind(str(path))
    sink.settimeout(1)
    n = Notifier(str(path))
    n.ready("lidar and base up")
    assert sink.recv(1024) == b"READY=1\nSTATUS=lidar and base up"
    n.watchdog()
    assert sink.recv(1024) == b"WATCHDOG=1"
    n.close()
    sink.close()


def test_no_socket_is_a_no_op(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NOTIFY_SOCKET", raising=False)
    n = Notifier()
    assert not n.enabled
    n.ready("x")  # nothing to send to, nothing raised


def test_watchdog_interval(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WATCHDOG_USEC", "4000000")
    monkeypatch.delenv("WATCHDOG_PID", raising=False)
    assert Notifier.watchdog_interval() == 2.0
    monkeypatch.setenv("WATCHDOG_PID", "1")
    assert Notifier.watchdog_interval() is None


def _drain(sink: socket.socket) -> list[bytes]:
    out = []
    while True:
        try:
            out.append(sink.recv(1024))
        except BlockingIOError:
            return out


async def test_keep_alive_pings_while_the_loop_beats_and_stops_when_it_is_stuck(tmp_path: Path) -> None:
    path = tmp_path / "notify"
    sink = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sink.bind(str(path))
    sink.setblocking(False)
    n, heartbeat, interval = Notifier(str(path)), Heartbeat(), 0.05
    received: list[bytes] = []

    async def loop_goes_round() -> None:
        while True:
            heartbeat.beat()
            await asyncio.sleep(0.01)

    beating = asyncio.create_task(loop_goes_round())
    pinger = asyncio.create_task(keep_alive(n, heartbeat, interval))
    try:
        await eventually(lambda: received.extend(_drain(sink)) or len(received) >= 3, "pings")
        assert set(received) == {b"WATCHDOG=1"}
        beating.cancel()  # the loop is stuck from here on
        await eventually(lambda: heartbeat.age() > 2 * interval, "the heartbeat is old")
        _drain(sink)  # pings sent before it was
        await asyncio.sleep(6 * interval)  # an absence cannot be awaited: six ping intervals
        assert _drain(sink) == []  # systemd kills the daemon WatchdogSec later
    finally:
        beating.cancel()
        pinger.cancel()
        n.close()
        sink.close()
