"""ARCOS benchmarks: SIP parsing and framing, and command round trips through a real pty.

    .venv/bin/python bench/bench_arcos.py

The round trips run the emulator and the client in one asyncio loop (as the tests do), so they
include two event-loop wake-ups and the pty's kernel path; a real robot at 9600 baud adds the wire
time (~1 ms per byte) on top.
"""

from __future__ import annotations

import asyncio
import dataclasses
import os
import statistics
import tempfile
import time
import tty
from collections.abc import Callable
from pathlib import Path

from glassbot import log
from glassbot.drivers import arcos
from glassbot.drivers.arcos import Command
from glassbot.drivers.aria_p3dx import P3dx
from glassbot.sim.clock import SimClock
from glassbot.sim.p3dx_emulator import P3dxEmulator
from glassbot.sim.robot import SimRobot


def _row(name: str, samples_s: list[float], unit: str = "us") -> None:
    scale = 1e6 if unit == "us" else 1e3
    s = sorted(samples_s)
    med = statistics.median(s) * scale
    p90 = s[int(0.9 * (len(s) - 1))] * scale
    p99 = s[int(0.99 * (len(s) - 1))] * scale
    print(f"{name:<44} {med:>10.2f} {p90:>10.2f} {p99:>10.2f} {unit:>4}  (n={len(s)})")


def _time_each(fn: Callable[[], object], n: int, batch: int = 100) -> list[float]:
    """Per-call seconds, measured in batches so the timer's cost does not dominate."""
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        out.append((time.perf_counter() - t0) / batch)
    return out


def bench_codec() -> None:
    minimal = arcos.Sip(
        moving=True,
        xpos=1000,
        ypos=65036,
        thpos=1024,
        left_vel=150,
        right_vel=250,
        battery=130,
        stall_bumpers=0,
        control=0,
        flags=0x1F,
        compass=0,
        sonars=((0, 2500), (7, 5000)),
        grip_state=0,
        anport=0,
        analog=0,
        digin=255,
        digout=0,
        battery_x10=130,
        charge_state=0,
        rotvel=160,
        fault_flags=0,
    )
    full = dataclasses.replace(  # every optional field, and all 16 sonars
        minimal,
        sonars=tuple((i, 1000 + i) for i in range(16)),
        latvel=0,
        temperature=30,
        state_of_charge=90,
        uc_time=1,
        flags3=0,
    )
    small, big = arcos.encode_sip(minimal), arcos.encode_sip(full)
    stream = small * 1000
    odo = arcos.OdometryIntegrator.for_subclass("p3dx-sh")
    for _ in range(1000):  # warm up
        arcos.parse_sip(small)
    print(f"{'codec':<44} {'median':>10} {'p90':>10} {'p99':>10}")
    _row(f"parse_sip, {len(small)}-byte SIP (2 sonars)", _time_each(lambda: arcos.parse_sip(small), 300))
    _row(f"parse_sip, {len(big)}-byte SIP (16 sonars, all)", _time_each(lambda: arcos.parse_sip(big), 300))
    sip = arcos.parse_sip(small)
    _row(
        "OdometryIntegrator.update + velocities",
        _time_each(lambda: (odo.update(sip), odo.velocities(sip)), 300),
    )
    _row("encode_sip (emulator side)", _time_each(lambda: arcos.encode_sip(minimal), 300))
    _row("encode(VEL, 200)", _time_each(lambda: arcos.encode(Command.VEL, 200), 300))

    def frame_stream() -> None:
        arcos.Framer().feed(stream)

    per_packet = [t / 1000 for t in _time_each(frame_stream, 30, batch=1)]
    _row("Framer.feed, per SIP (1000 SIPs in one feed)", per_packet)

    def frame_bytewise() -> None:
        f = arcos.Framer()
        for i in range(len(small)):
            f.feed(small[i : i + 1])

    _row("Framer.feed, one SIP a byte at a time", _time_each(frame_bytewise, 100, batch=20))


class _RawClient:
    def __init__(self, path: Path) -> None:
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self.framer = arcos.Framer()
        self.queue: asyncio.Queue[bytes] = asyncio.Queue()
        asyncio.get_running_loop().add_reader(self.fd, self._readable)

    def _readable(self) -> None:
        for p in self.framer.feed(os.read(self.fd, 4096)):
            self.queue.put_nowait(p)

    async def round_trip(self, packet: bytes, want_type: int) -> float:
        t0 = time.perf_counter()
        os.write(self.fd, packet)
        while True:
            p = await self.queue.get()
            if p[3] == want_type:
                return time.perf_counter() - t0

    def close(self) -> None:
        asyncio.get_running_loop().remove_reader(self.fd)
        os.close(self.fd)


async def bench_pty() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p3dx"
        async with P3dxEmulator(SimRobot(), SimClock(), pty_path=path):
            client = _RawClient(path)
            try:
                echo = [await client.round_trip(arcos.encode(0), 0x00) for _ in range(500)]
                await client.round_trip(arcos.encode(1), 0x01)  # finish the handshake, then OPEN
                await client.round_trip(arcos.encode(2), 0x02)
                await client.round_trip(arcos.encode(Command.OPEN), arcos.PacketType.SIP_STOPPED)
                config = [await client.round_trip(arcos.encode(Command.CONFIG, 1), 0x20) for _ in range(300)]
                os.write(client.fd, arcos.encode(Command.CLOSE))
            finally:
                client.close()
            connects = []
            for _ in range(5):
                t0 = time.perf_counter()
                async with P3dx(str(path)):
                    connects.append(time.perf_counter() - t0)
        print()
        print(f"{'through a pty (emulator in the same loop)':<44} {'median':>10} {'p90':>10} {'p99':>10}")
        _row("SYNC0 -> echo round trip", echo)
        _row("CONFIG -> CONFIGpac round trip", config)
        _row("P3dx connect (sync, OPEN, CONFIG, ENABLE)", connects, unit="ms")


def main() -> None:
    log.setup(level="warning")
    bench_codec()
    asyncio.run(bench_pty())


if __name__ == "__main__":
    main()
