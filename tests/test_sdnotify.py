from __future__ import annotations

import socket
from pathlib import Path

import pytest

from glassbot.sdnotify import Notifier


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
