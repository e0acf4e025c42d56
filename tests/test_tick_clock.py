"""Device µs ticks → host time: across the 32-bit wrap, at a clock rate ≠ 1, through bursts and reboots."""

from __future__ import annotations

import numpy as np
import pytest

from glassbot.drivers.tick_clock import TickClock

WRAP = 1 << 32


def _feed(clock: TickClock, ticks: np.ndarray, hosts: np.ndarray) -> None:
    for tick, host in zip(ticks, hosts, strict=True):
        clock.observe(int(tick) % WRAP, float(host))


def test_stamps_follow_the_device_across_the_32_bit_wrap() -> None:
    rng = np.random.default_rng(1)
    k = np.arange(300)
    ticks = WRAP - 3_000_000 + k * 40_000  # 25 Hz, wrapping after 3 s
    true_host = 500.0 + (ticks - ticks[0]) * 1e-6
    latency = 0.0002 + rng.exponential(0.002, len(k))  # link and scheduling delay, never negative
    clock = TickClock()
    errors = []
    for tick, host, lat in zip(ticks, true_host, latency, strict=True):
        clock.observe(int(tick) % WRAP, float(host + lat))
        generation = int(tick - 30_000) % WRAP  # the first beam, 30 ms before transmission
        errors.append(clock.to_host(generation) - (host - 0.030))
    assert clock.resets == 0
    # After a second of scans the stamps sit within a millisecond of the truth, wrap or not.
    assert np.max(np.abs(errors[25:])) < 1e-3
    assert np.all(np.diff(errors[25:]) < 2e-3)


def test_a_device_clock_at_another_rate_is_fitted() -> None:
    clock = TickClock()
    k = np.arange(100)
    ticks = k * 20_000  # a simulation running 4x: 20 ms of device time per 5 ms of host time
    _feed(clock, ticks, 10.0 + k * 0.005 + 0.0003)
    assert clock.rate == pytest.approx(0.25, rel=1e-6)
    assert clock.to_host(int(ticks[-1])) == pytest.approx(10.0 + 99 * 0.005 + 0.0003, abs=1e-6)


def test_a_late_burst_does_not_drag_the_stamps() -> None:
    clock = TickClock()
    k = np.arange(100)
    hosts = 1.0 + k * 0.04 + 0.001
    hosts[60:70] = hosts[70] + 0.001  # a stalled link delivers ten scans at once
    _feed(clock, k * 40_000, hosts)
    assert clock.to_host(65 * 40_000) == pytest.approx(1.0 + 65 * 0.04 + 0.001, abs=5e-4)


def test_a_counter_that_restarts_resets_the_fit() -> None:
    clock = TickClock()
    _feed(clock, np.arange(50) * 40_000, 100.0 + np.arange(50) * 0.04)
    clock.observe(1_000, 130.0)  # the unit rebooted: its counter starts again near 0
    assert clock.resets == 1
    assert clock.to_host(1_000) == pytest.approx(130.0)
    clock.observe(41_000, 130.04)
    assert clock.to_host(41_000) == pytest.approx(130.04)


def test_to_host_needs_an_observation() -> None:
    with pytest.raises(RuntimeError):
        TickClock().to_host(0)
