"""Maps a device's wrapping microsecond counter to host monotonic time. Pure: no clock is read here.

The LMS1xx stamps each scan with two 32-bit µs counters since power-on (generation and
transmission); they wrap every 2³² µs ≈ 71.6 min and run at the device's crystal rate (or at the
simulation clock's rate in the emulator), not at the host's. Each received telegram gives one pair
(transmission tick, host receive time). Over the recent pairs we fit host = a + b·device:

- the slope b along the lower envelope (the least-delayed pair in each half of the window), once
  the pairs span `min_span_s`; before that b = 1. It absorbs crystal drift and a simulation rate ≠ 1;
- the offset a along the lower envelope, i.e. from the pair that arrived with the least delay, so
  that queueing bursts (a stalled link that catches up) do not drag the stamps late.

A pair that lands far from the fit (the counter jumped: the device rebooted, or the host clock did)
starts a new fit; `resets` counts those. The stamps still carry the link's minimal latency (≈0.1 ms
on a direct Ethernet link), which nothing on the host side can measure.
"""

from __future__ import annotations

from collections import deque

import numpy as np


class TickClock:
    def __init__(
        self,
        window: int = 64,
        *,
        bits: int = 32,
        tick_s: float = 1e-6,
        min_span_s: float = 0.2,
        max_jump_s: float = 0.5,
        max_late_s: float = 10.0,
    ) -> None:
        if window < 2:
            raise ValueError("window must hold at least 2 pairs")
        self._modulus = 1 << bits
        self._tick_s = tick_s
        self._min_span = min_span_s
        self._max_jump = max_jump_s
        self._max_late = max_late_s
        self._pairs: deque[tuple[int, float]] = deque(maxlen=window)
        self._last: int | None = None  # unwrapped tick of the newest pair
        self._a = 0.0  # host = a + b * (tick - origin) * tick_s
        self._b = 1.0
        self._origin = 0
        self.resets = 0

    @property
    def ready(self) -> bool:
        return self._last is not None

    @property
    def rate(self) -> float:
        """Host seconds per device second."""
        return self._b

    def _unwrap(self, tick: int) -> int:
        """The unwrapped tick nearest to the newest one (handles a tick just before or after a wrap)."""
        assert self._last is not None
        m = self._modulus
        t = self._last - self._last % m + tick
        if t - self._last > m // 2:
            t -= m
        elif self._last - t > m // 2:
            t += m
        return t

    def observe(self, tick: int, host_time: float) -> None:
        """One (device tick, host time it was received) pair, typically the transmission tick."""
        tick %= self._modulus
        if self._last is None:
            self._start(tick, host_time)
            return
        t = self._unwrap(tick)
        residual = host_time - (self._a + self._b * (t - self._origin) * self._tick_s)
        # Transmission ticks never go back, and never arrive much earlier than the fit allows: if
        # they do, the counter restarted (a reboot) or jumped. Very late ones mean the fit is stale.
        if t < self._last or residual < -self._max_jump or residual > self._max_late:
            self.resets += 1
            self._start(tick, host_time)
            return
        self._last = t
        self._pairs.append((t, host_time))
        self._fit()

    def _start(self, tick: int, host_time: float) -> None:
        self._pairs.clear()
        self._last = tick
        self._origin = tick
        self._a = host_time
        self._b = 1.0
        self._pairs.append((tick, host_time))

    def _fit(self) -> None:
        n = len(self._pairs)
        ticks = np.fromiter((p[0] for p in self._pairs), dtype=np.float64, count=n)
        hosts = np.fromiter((p[1] for p in self._pairs), dtype=np.float64, count=n)
        x = (ticks - self._origin) * self._tick_s
        b = self._b
        if n >= 4 and x[-1] - x[0] >= self._min_span:
            # The slope of the lower envelope: the least-delayed pair of each half of the window,
            # chosen with the current slope, twice. Late pairs (bursts) never enter it.
            half = n // 2
            for _ in range(2):
                r = hosts - b * x
                i = int(np.argmin(r[:half]))
                j = half + int(np.argmin(r[half:]))
                if x[j] - x[i] >= self._min_span / 2:
                    candidate = (hosts[j] - hosts[i]) / (x[j] - x[i])
                    if 0.01 < candidate < 100.0:
                        b = float(candidate)
        self._b = b
        self._a = float((hosts - b * x).min())

    def to_host(self, tick: int) -> float:
        """Host time of a device tick near the recent ones (e.g. a scan's generation tick)."""
        if self._last is None:
            raise RuntimeError("TickClock.to_host before any observe()")
        t = self._unwrap(tick % self._modulus)
        return self._a + self._b * (t - self._origin) * self._tick_s
