"""Byte-level faults between the Lms100 driver and the emulator: it recovers or fails clearly, never hangs."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator

import numpy as np
import pytest

from glassbot.drivers.sick_lms100 import DialectError, Lms100
from glassbot.errors import DeviceError, DeviceLost, DeviceTimeout
from glassbot.sim.clock import SimClock
from glassbot.sim.lms100_emulator import Lms100Emulator
from glassbot.sim.scan_source import FixedScanSource
from tests.fakes.poll import eventually
from tests.fakes.tcp_proxy import TcpProxy
from tests.test_lms100_client import FAST, make_lidar, take

# Small scans keep the byte-by-byte proxy cheap: 25 Hz, 0.5°, no RSSI (≈2.5 kB a telegram).
SMALL = {"scan_frequency_hz": 25, "angular_resolution_deg": 0.5, "rssi": False}


@pytest.fixture
async def emu() -> AsyncIterator[Lms100Emulator]:
    async with Lms100Emulator(FixedScanSource(radius=2.5), SimClock(), boot_delay=0.0, **FAST) as e:
        yield e


@pytest.fixture
async def proxy(emu: Lms100Emulator) -> AsyncIterator[TcpProxy]:
    async with TcpProxy("127.0.0.1", emu.port) as p:
        yield p


async def test_every_byte_in_its_own_segment(proxy: TcpProxy) -> None:
    proxy.split = 1
    # One write per byte: on a loaded machine the proxy can fall below the scan rate, so the
    # link's 2 s staleness check would fire. This test is about framing across segments, not
    # throughput: the staleness limit is the test's whole time.
    async with asyncio.timeout(15), make_lidar(proxy.port, stale_timeout=15.0, **SMALL) as lidar:
        scans = await take(lidar, 3)
    assert all(len(s.ranges) == 541 and np.all(s.ranges == np.float32(2.5)) for s in scans)
    assert proxy.bytes_down > 3 * 2000


async def test_the_connection_dropped_mid_telegram_is_a_clear_device_lost(proxy: TcpProxy) -> None:
    async with asyncio.timeout(10), make_lidar(proxy.port, **SMALL) as lidar:
        await take(lidar, 1)
        proxy.cut_after(1200)  # half a telegram
        with pytest.raises(DeviceLost, match=r"127\.0\.0\.1"):
            await take(lidar, 1000)
        stats = lidar.stats
    assert stats.malformed == 0  # the half telegram was never taken for a scan


async def test_a_long_stall_is_a_timeout_and_close_stays_bounded(
    emu: Lms100Emulator, proxy: TcpProxy
) -> None:
    async with asyncio.timeout(10):
        lidar = make_lidar(proxy.port, stale_timeout=0.3, close_timeout=0.3, **SMALL)
        await lidar.connect()
        await take(lidar, 1)
        proxy.stall()
        with pytest.raises(DeviceTimeout, match="no scan for"):
            await take(lidar, 1000)
        await lidar.close()  # nothing comes back through the stalled link: close does not wait forever


async def test_a_short_stall_is_ridden_out_and_late_scans_keep_their_device_times(
    emu: Lms100Emulator, proxy: TcpProxy
) -> None:
    async with (
        asyncio.timeout(10),
        make_lidar(proxy.port, stale_timeout=3.0, queue_size=32, **SMALL) as lidar,
    ):
        before = await take(lidar, 10)
        proxy.stall()
        sent = emu.telegram_counter
        await eventually(lambda: emu.telegram_counter >= sent + 6, "six scans wait in the stalled link")
        proxy.resume()
        after = await take(lidar, 12)
        stats = lidar.stats
    counters = [s.scan_counter for s in before + after]
    assert np.all(np.diff(counters) == 1)  # the unit's backlog arrived; nothing was lost
    assert stats.dropped == 0 and stats.scans_missed == 0
    # The scans that waited in the stalled link are stamped when they were measured, not when they came.
    steps = np.diff([s.stamp for s in after])
    assert np.all(np.abs(steps - 0.04) < 0.01)


async def test_garbage_on_the_line_is_dropped_and_counted(proxy: TcpProxy) -> None:
    async with asyncio.timeout(10), make_lidar(proxy.port, **SMALL) as lidar:
        await take(lidar, 2)
        for junk in (b"\x00\xff\x03junk", b"\x02sSN LMDscandata 1 1 ZZ", b"\x02\x03", b"noise\x02sRA"):
            proxy.inject(junk)
            await take(lidar, 2)
        stats = lidar.stats
    assert stats.garbage_bytes > 0
    assert stats.malformed + stats.discarded_frames >= 1


async def test_a_reboot_fails_the_driver_and_a_new_one_gets_going_again(
    emu: Lms100Emulator, proxy: TcpProxy
) -> None:
    emu.boot_delay = 0.2
    async with asyncio.timeout(15):
        lidar = make_lidar(proxy.port, **SMALL)
        await lidar.connect()
        await take(lidar, 1)
        reboot = asyncio.create_task(proxy.reboot(0.4, on_down=emu.power_cycle))
        with pytest.raises(DeviceLost):
            await take(lidar, 1000)
        await lidar.close()
        # What the daemon does: a new driver, capped backoff, until the unit answers again.
        refused = 0
        delay = 0.05
        while True:
            lidar = make_lidar(proxy.port, connect_timeout=0.5, **SMALL)
            try:
                await lidar.connect()
                break
            except DeviceError:
                refused += 1
                await asyncio.sleep(delay)
                delay = min(delay * 2, 0.2)
        await reboot
        assert refused >= 1
        # The unit came back with its factory config and streaming off; the start-up redid it all.
        assert emu.power_cycles == 1 and (emu.scan_config.frequency, emu.scan_config.resolution) == (
            2500,
            5000,
        )
        scans = await take(lidar, 3)
        await lidar.close()
    assert len(scans[0].ranges) == 541


async def test_a_cola_b_port_is_named_and_the_fix_given() -> None:
    async with (
        asyncio.timeout(10),
        Lms100Emulator(FixedScanSource(), SimClock(), dialect="B") as emu,
    ):
        with pytest.raises(DialectError) as info:
            await make_lidar(emu.port).connect()
    message = str(info.value)
    assert "CoLa-B" in message and f":{emu.port}" in message
    assert "2111" in message and "sWN EIHstCola 0" in message


async def test_a_silent_peer_is_a_timeout_with_a_hint() -> None:
    peers: list[asyncio.StreamWriter] = []

    async def silent(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        peers.append(writer)  # reads, never answers (as a CoLa-B port does with CoLa-A, say)

    server = await asyncio.start_server(silent, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    try:
        async with asyncio.timeout(10):
            with pytest.raises(DeviceTimeout) as info:
                await make_lidar(port, request_timeout=0.3).connect()
    finally:
        server.close()
        for w in peers:
            w.close()
    assert "no answer to 'sRN DeviceIdent' within 0.3 s" in str(info.value)
    assert "CoLa-A port" in str(info.value) and "sWN EIHstCola 0" in str(info.value)


async def test_nothing_listening_is_device_lost() -> None:
    server = await asyncio.start_server(lambda r, w: None, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    server.close()
    await server.wait_closed()
    async with asyncio.timeout(10):
        with pytest.raises(DeviceLost, match="cannot connect"):
            await Lms100("127.0.0.1", port, connect_timeout=1.0).connect()
