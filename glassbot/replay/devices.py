"""Recorded device bytes → scans and odometry, through the codecs, as the drivers decoded them.

Each class follows what its driver does with the bytes of one connection, and no more: the same
framer, the same parser, the same stamps (the laser's tick clock fitted over the same receive times;
a SIP stamped at its first byte on a serial line). What the drivers do with time (timeouts,
reconnects) is not here: a reconnect is a new session in the recording, and a new decoder here.

Not replayed: a HOSTBAUD switch (`base.host_baud`, off by default) decodes at the starting baud, so
SIP stamps after it differ by the line-time difference.
"""

from __future__ import annotations

from typing import Any

from glassbot.drivers import arcos, cola_a
from glassbot.drivers.arcos import Command
from glassbot.drivers.aria_p3dx import first_byte_times
from glassbot.drivers.sopas import TelegramError
from glassbot.drivers.tick_clock import TickClock
from glassbot.types import LaserScan, Odometry

_SCAN_PREFIX = b"sSN LMDscandata "


class LidarDecoder:
    """One `Lms100` connection's reads → the scans it queued (duplicates and malformed ones dropped)."""

    def __init__(self) -> None:
        self._framer = cola_a.Framer()
        self._clock = TickClock()
        self._last_counters: tuple[int, int] | None = None
        self.malformed = 0

    def rx(self, data: bytes, received: float) -> list[LaserScan]:
        scans = []
        for payload in self._framer.feed(data):
            if not payload.startswith(_SCAN_PREFIX):
                continue  # replies and other events
            try:
                telegram = cola_a.parse_scan_telegram(payload)
                counters = (telegram.scan_counter, telegram.telegram_counter)
                repeat = counters == self._last_counters
                self._last_counters = counters
                if repeat:
                    continue
                self._clock.observe(telegram.transmission_us, received)
                scans.append(telegram.to_laser_scan(self._clock.to_host(telegram.generation_us)))
            except TelegramError:
                self.malformed += 1
        return scans


class BaseDecoder:
    """One `P3dx` connection's reads and writes → the odometry of every SIP after OPEN."""

    def __init__(self, settings: dict[str, Any], *, streaming: bool = False) -> None:
        """`streaming`: the bytes start after OPEN (a recording that starts inside the session)."""
        self._framer = arcos.Framer()
        self._baud: int | None = int(settings.get("baud", 9600)) if settings.get("serial", True) else None
        self._fallback = arcos.params_for(str(settings.get("subclass", "p3dx-sh")))
        self._integrator = arcos.OdometryIntegrator(self._fallback)
        self._streaming = streaming
        self.bad_sips = 0

    def tx(self, data: bytes) -> None:
        """A command as sent: after OPEN, SIPs are odometry (before it, the handshake's replies)."""
        for packet in arcos.Framer().feed(data):
            if packet[3] == Command.OPEN:
                self._streaming = True

    def rx(self, data: bytes, received: float) -> list[Odometry]:
        return self._packets(self._framer.feed(data), received)

    def expire(self, now: float) -> list[Odometry]:
        """The driver gave up a stalled partial packet at `now`."""
        return self._packets(self._framer.expire(), now)

    def _packets(self, packets: list[bytes], t: float) -> list[Odometry]:
        out = []
        for packet, stamp in zip(
            packets, first_byte_times(packets, t, self._framer.buffered, self._baud), strict=True
        ):
            kind = packet[3]
            if self._streaming and kind in arcos.SIP_TYPES:
                try:
                    sip = arcos.parse_sip(packet)
                except arcos.ArcosError:
                    self.bad_sips += 1
                    continue
                pose = self._integrator.update(sip)
                v, omega = self._integrator.velocities(sip)
                out.append(
                    Odometry(
                        pose,
                        v,
                        omega,
                        stamp,
                        motors_enabled=sip.motors_enabled,
                        stalled=sip.stalled,
                        battery_v=sip.battery_volts,
                    )
                )
            elif not self._streaming and kind == arcos.PacketType.SYNC2:
                self._integrator = arcos.OdometryIntegrator(self._params(packet))
        return out

    def _params(self, sync2: bytes) -> arcos.RobotParams:
        """The robot's subclass picks the odometry scale, as the driver's `_choose_params` does."""
        try:
            return arcos.params_for(arcos.parse_sync2(sync2).subclass)
        except arcos.ArcosError:
            return self._fallback
