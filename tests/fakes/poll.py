"""Waiting for a device's state to change, bounded, with a failure that says what did not happen."""

from __future__ import annotations

import asyncio
from collections.abc import Callable


async def eventually(
    condition: Callable[[], bool],
    what: str,
    *,
    within: float = 5.0,
    every: float = 0.02,
    tick: Callable[[], object] | None = None,
) -> None:
    """Until `condition()` holds (calling `tick()` at each poll, e.g. to keep a watchdog fed)."""
    try:
        async with asyncio.timeout(within):
            while True:
                if condition():
                    return
                if tick is not None:
                    tick()
                await asyncio.sleep(every)
    except TimeoutError:
        raise AssertionError(f"not within {within:g} s: {what}") from None
