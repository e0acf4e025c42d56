"""Parsing an LMS100 scan telegram: 1081 beams, DIST1 + RSSI1 (16 bit), CoLa-A. Target ≤ 300 µs median.

    .venv/bin/python bench/bench_cola_a.py

Also shown for comparison: the same scan in CoLa-B, the framer, and the emulator's encoder; and the
framer on a 256 KiB flood of junk full of STX bytes (a peer gone wrong), which must stay linear: one
feed holds the event loop for as long as it takes.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from glassbot.drivers import cola_a, cola_b
from glassbot.drivers.sopas import ScanChannel, ScanTelegram

TARGET_US = 300.0


def telegram() -> ScanTelegram:
    rng = np.random.default_rng(42)
    dist = rng.integers(500, 20000, 1081).astype(np.uint16)
    dist[rng.random(1081) < 0.05] = 0  # some beams without echo
    rssi = rng.integers(0, 65535, 1081).astype(np.uint16)  # 4 hex digits: the slow case
    return ScanTelegram(
        version=1,
        device_number=1,
        serial_number=0x114097A,
        device_status=(0, 0),
        telegram_counter=0xF768,
        scan_counter=0xF76A,
        generation_us=0x74287D59,
        transmission_us=0x74288993,
        inputs=(0, 0),
        outputs=(1, 0),
        layer_angle=0,
        scan_frequency=2500,
        measurement_frequency=360,
        channels16=(
            ScanChannel("DIST1", 1.0, 0.0, -450000, 2500, dist),
            ScanChannel("RSSI1", 1.0, 0.0, -450000, 2500, rssi),
        ),
    )


def junk(size: int = 256 * 1024) -> dict[str, bytes]:
    """Floods without one complete frame: every byte an STX, one in four, and one in 64."""
    rng = np.random.default_rng(7)
    noise = rng.integers(0x20, 0x7F, size, dtype=np.uint8)  # printable: neither STX nor ETX
    out = {"all STX": bytes([cola_a.STX]) * size}
    for every in (4, 64):
        flood = noise.copy()
        flood[::every] = cola_a.STX
        out[f"1 in {every} STX"] = flood.tobytes()
    return out


def measure(fn: Callable[[], object], n: int = 2000) -> np.ndarray:
    for _ in range(min(50, n)):  # warm-up (caches, lazy tables)
        fn()
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out * 1e6


def main() -> None:
    t = telegram()
    ascii_payload = cola_a.encode_scan(t)
    binary_payload = cola_b.encode_scan(t)
    wire = cola_a.frame(ascii_payload)
    assert len(cola_a.parse_scan(ascii_payload).ranges) == 1081

    def framed() -> object:
        return cola_a.parse_scan(cola_a.Framer().feed(wire)[0])

    cases: list[tuple[str, Callable[[], object], int]] = [
        ("cola_a.parse_scan (1081 DIST1+RSSI1)", lambda: cola_a.parse_scan(ascii_payload), 2000),
        ("cola_a.parse_scan_telegram", lambda: cola_a.parse_scan_telegram(ascii_payload), 2000),
        ("Framer.feed + parse_scan", framed, 2000),
        ("cola_b.parse_scan (same scan)", lambda: cola_b.parse_scan(binary_payload), 2000),
        ("cola_a.encode_scan (emulator)", lambda: cola_a.encode_scan(t), 2000),
    ]
    for what, flood in junk().items():
        cases.append((f"Framer.feed 256 KiB junk, {what}", lambda f=flood: cola_a.Framer().feed(f), 20))
    print(f"telegram: {len(ascii_payload)} bytes CoLa-A, {len(binary_payload)} bytes CoLa-B")
    print(f"{'case':40s} {'median µs':>10s} {'p90 µs':>8s} {'min µs':>8s}")
    medians = {}
    for name, fn, n in cases:
        us = measure(fn, n)
        medians[name] = float(np.median(us))
        print(f"{name:40s} {np.median(us):10.1f} {np.percentile(us, 90):8.1f} {us.min():8.1f}")
    headline = medians[cases[0][0]]
    verdict = "meets" if headline <= TARGET_US else "MISSES"
    print(f"\nparse_scan median {headline:.1f} µs {verdict} the target of {TARGET_US:.0f} µs")


if __name__ == "__main__":
    main()
