"""Capped exponential backoff with jitter, for reconnecting a device that dropped."""

from __future__ import annotations

import random


class Backoff:
    """Delays of initial, 2·initial, 4·initial … capped at `maximum`, each with ±`jitter` spread.

    Jitter keeps two devices that dropped together (a shared power rail) from retrying in lockstep.
    `reset()` after a connection that worked.
    """

    def __init__(self, initial: float, maximum: float, jitter: float = 0.1, rng: random.Random | None = None):
        if not 0 < initial <= maximum:
            raise ValueError(f"need 0 < initial <= maximum, got {initial}, {maximum}")
        self.initial = initial
        self.maximum = maximum
        self.jitter = jitter
        self._rng = rng or random.Random()
        self._next = initial
        self.attempts = 0

    def next_delay(self) -> float:
        delay = self._next
        self._next = min(self.maximum, self._next * 2.0)
        self.attempts += 1
        spread = delay * self.jitter
        return max(0.0, delay + self._rng.uniform(-spread, spread))

    def reset(self) -> None:
        self._next = self.initial
        self.attempts = 0
