"""The simulation's one clock, shared by the world, the robot and both emulators.

`rate` > 1 runs faster than real time (the tests use it); the devices' own counters follow this
clock, so a client sees a consistent device, only a quicker one.
"""

from __future__ import annotations

import asyncio
import time


class SimClock:
    def __init__(self, rate: float = 1.0, start: float = 0.0) -> None:
        if rate <= 0:
            raise ValueError(f"rate must be positive, got {rate}")
        self.rate = rate
        self._t0_host = time.monotonic()
        self._t0_sim = start

    def now(self) -> float:
        """Simulated seconds since the start."""
        return self._t0_sim + (time.monotonic() - self._t0_host) * self.rate

    def to_host(self, sim_seconds: float) -> float:
        """Host seconds that a span of simulated seconds takes."""
        return sim_seconds / self.rate

    async def sleep(self, sim_seconds: float) -> None:
        await asyncio.sleep(max(0.0, sim_seconds) / self.rate)

    async def sleep_until(self, sim_time: float) -> None:
        await self.sleep(sim_time - self.now())
