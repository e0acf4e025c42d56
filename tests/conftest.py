"""Suite-wide settings: asyncio debug mode, a test fails when a callback blocks the loop, and log lines
go to stderr as the CLI sends them."""

from __future__ import annotations

import asyncio
import gc
import logging
import sys
from collections.abc import Iterator

import pytest

from glassbot import log

# A callback that holds the loop longer than this is a bug (a blocking call inside `async def`).
# Generous, so that a loaded 2-core CI machine does not trip it; `time.sleep(1)` still does.
SLOW_CALLBACK_S = 0.5


def _debug_loop() -> asyncio.AbstractEventLoop:
    loop = asyncio.new_event_loop()
    loop.set_debug(True)
    loop.slow_callback_duration = SLOW_CALLBACK_S
    return loop


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels() -> None:
    """Compile (or load from numba's cache) every kernel once, before any test's loop runs: a compile
    holds the GIL for up to a second, which stalls the loop of every thread, so on a fresh clone
    (an empty cache) the first test to reach a kernel would fail as a blocked loop."""
    from glassbot.config import Config
    from glassbot.daemon import warm_up
    from glassbot.sim.runner import compile_kernels

    warm_up(Config())
    compile_kernels()


@pytest.fixture(autouse=True)
def _earlier_tests_objects_frozen() -> None:
    """What the tests before this one left (pytest's reports, numba's compiled kernels, garbage) is
    collected and then frozen, out of every later collection. Otherwise a full collection inside a
    test walks a worker's whole history: measured 110-180 ms of one core with 220,000 objects late in
    the suite, and over 0.5 s on a loaded 2-core machine, which `_fail_on_blocked_loop` then blamed on
    whatever callback happened to allocate (a control connection's first step, twice)."""
    gc.collect()
    gc.freeze()


@pytest.fixture(autouse=True)
def _logs_on_stderr() -> None:
    """Unconfigured, structlog prints to stdout: a daemon running in the test's process would then
    write its log lines into the stdout of a command the test parses (`status --json`)."""
    log.setup("info", json=False, stream=sys.stderr)


# Modules whose tests drive a simulated robot in real time: they wait on simulated seconds more than
# they use the CPU. Under pytest-xdist (`make test` runs two workers) each group runs on one worker,
# one test after another, so that no more than two missions ever run at once on a 2-core machine;
# the other tests fill the gaps.
REALTIME_GROUPS = {
    "test_daemon_e2e": "missions",
    "test_daemon_outages_e2e": "devices",
    "test_replay": "devices",
    "test_demo_cli": "devices",
    "test_control_daemon": "devices",
    "test_mission_cli": "devices",
    "test_base_cli": "devices",
    "test_sim_cli": "devices",
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        group = REALTIME_GROUPS.get(item.module.__name__.rsplit(".", 1)[-1] if item.module else "")
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))


def pytest_asyncio_loop_factories(config: pytest.Config, item: pytest.Item) -> dict[str, object]:
    """Every asyncio test runs on a loop in debug mode."""
    return {"debug": _debug_loop}


class _SlowCallbacks(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.records: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        msg = record.getMessage()
        if msg.startswith("Executing") and " took " in msg:
            self.records.append(msg)


@pytest.fixture(autouse=True)
def _fail_on_blocked_loop() -> Iterator[None]:
    handler = _SlowCallbacks()
    logger = logging.getLogger("asyncio")
    logger.addHandler(handler)
    try:
        yield
    finally:
        logger.removeHandler(handler)
    if handler.records:
        pytest.fail("the event loop was blocked:\n" + "\n".join(handler.records))
