"""asyncio client for a Pioneer P3-DX over ARCOS: a serial port, or ``tcp://host:port`` for simulators.

    async with P3dx("/dev/ttyUSB0") as base:
        async for odo in base.odometry():
            await base.set_velocity(0.2, 0.0)

The first duty is that the robot stops when anything is wrong:

- `set_velocity()` clamps to the configured limits (and the robot's CONFIGpac limits) and sends VEL,
  then RVEL 4 ms later (the manual asks for 3–5 ms between commands).
- If the caller does not call `set_velocity()` again within `command_timeout_s`, the driver commands
  zero itself. It re-sends a fresh setpoint every 0.5 s (a byte lost on the line must not leave an old
  setpoint), never a stale one: ARIA's blind refresh would keep a dead controller's command alive.
- A PULSE goes out whenever nothing else was sent for 0.5 s (a quarter of the robot's watchdog at
  most), so the firmware watchdog never fires while we are healthy; it stays the backstop.
- A robot that sends no SIP for `silent_cycles` SIP cycles is sent STOP and commanded zero whatever
  `set_velocity()` asks, but the session is kept: a link that stalls (a busy USB hub, a paused
  simulator) and comes back carries on with the same odometry, including whatever the robot rolled
  meanwhile (a new session would count from zero and lose it). Only after `lost_timeout_s` without a
  SIP does `odometry()`, and every later call, raise `DeviceTimeout`; a link that closes raises
  `DeviceLost` at once. The error says what was seen (silence, or bad packets).

The driver does not reconnect: it fails fast and clearly. Reconnecting, with capped backoff and the
robot held still, is the daemon's job; a fresh `P3dx` recovers a robot that a crashed client left
open (SIPs during sync: CLOSE, drain, sync again), and a serial robot stuck at another baud rate
(CLOSE at each rate).

Connecting: the serial port is opened exclusively (flock: a second glassbot on it is refused with
DeviceLost, not left to share the bytes); then SYNC0, SYNC1, SYNC2 with echo checks (the reply to
SYNC2 names the robot; its subclass picks the odometry scale), OPEN, CONFIG (the CONFIGpac gives the
SIP cycle, watchdog and limits), an optional HOSTBAUD switch on serial when the CONFIGpac allows it,
STOP, ENABLE 1 and a check of FLAGS bit 0. `reset_odometry()` re-zeroes the pose on the host (see
`arcos.OdometryIntegrator`).

Odometry stamps: the robot samples its state when it starts sending a SIP, and on a serial line the
last byte arrives a whole packet later (a 45-byte SIP takes 47 ms at 9600 baud: 2° of a turn at
0.8 rad/s, 11 cm on a wall 3 m away). So a SIP is stamped at its first byte: the receipt time minus
the line time of it and of every byte that came after it in the same read. A USB adapter's own
latency timer (FTDI: up to 16 ms) is not known here and is not taken off.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import math
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

import serial_asyncio_fast

from glassbot import log
from glassbot.config import BaseConfig
from glassbot.drivers import arcos
from glassbot.drivers.arcos import Command
from glassbot.drivers.base_url import parse_url
from glassbot.errors import DeviceError, DeviceLost, DeviceTimeout
from glassbot.types import Odometry, Pose2D, RawTap

_log = log.get_logger(__name__)

COMMAND_GAP_S = 0.004  # the manual: at most one command every 3–5 ms
KEEPER_PERIOD_S = 0.05
REFRESH_S = 0.5
SYNC_REPLY_TIMEOUT_S = 0.5  # ARIA waits 1 s; a healthy robot answers within a few ms
MAX_SILENT_SYNCS = 6  # ARIA gives up after 6 silent tries when nothing ever answered
CONFIG_TIMEOUT_S = 1.0
HOSTBAUD_CONFIRM_S = 0.9
CLOSE_BAUDS = (9600, 38400, 115200, 19200, 57600)  # ARIA's order


def first_byte_times(packets: list[bytes], t: float, tail: int, baud: int | None) -> list[float]:
    """When each packet of a read at `t` began to arrive: a serial line delivers its bytes at the line's
    pace, `tail` bytes came after the last packet; on TCP (`baud` None) all arrived at `t`."""
    if baud is None:
        return [t] * len(packets)
    byte_s = 10.0 / baud  # 8N1: a start bit, 8 data bits, a stop bit
    after = tail
    times = []
    for packet in reversed(packets):
        after += len(packet)
        times.append(t - after * byte_s)
    return times[::-1]


class _Link(asyncio.Protocol):
    """Bytes from the transport, framed; packets go to the driver with their receipt time."""

    def __init__(self, owner: P3dx) -> None:
        self._owner = owner
        self.framer = arcos.Framer()
        self.transport: asyncio.Transport | None = None
        self.closed = asyncio.get_running_loop().create_future()
        self.last_rx = time.monotonic()
        self.partial_since = self.last_rx

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self.transport = transport

    def data_received(self, data: bytes) -> None:
        t = time.monotonic()
        if self._owner.on_raw is not None:
            self._owner.on_raw("rx", data, t)
        was_partial = self.framer.partial
        packets = self.framer.feed(data)
        self.last_rx = t
        if packets or not was_partial:
            self.partial_since = t
        self._owner._on_packets(packets, t, self.framer.buffered)

    def connection_lost(self, exc: Exception | None) -> None:
        if not self.closed.done():
            self.closed.set_result(None)
        self._owner._on_lost(exc)

    def expire_stalled(self, now: float, max_packet_s: float) -> None:
        """Give up a partial packet when the line went quiet inside it, or it outlived any real packet."""
        if self.framer.partial and (now - self.last_rx > 0.1 or now - self.partial_since > max_packet_s):
            self.partial_since = now
            if self._owner.on_raw is not None:
                self._owner.on_raw("expire", b"", now)
            self._owner._on_packets(self.framer.expire(), now, self.framer.buffered)

    @property
    def usable(self) -> bool:
        return self.transport is not None and not self.transport.is_closing()


class P3dx:
    """A Pioneer P3-DX. `url` is a serial device (``/dev/ttyUSB0``) or ``tcp://host:8101``."""

    def __init__(
        self,
        url: str = "/dev/ttyUSB0",
        *,
        baud: int = 9600,
        host_baud: int = 0,
        subclass: str = "p3dx-sh",
        max_v: float = 0.5,
        max_omega: float = 1.0,
        command_timeout_s: float = 0.5,
        connect_timeout_s: float = 5.0,
        silent_cycles: int = 5,
        lost_timeout_s: float = 5.0,
        enable_motors: bool = True,
        sync_timeout_s: float = SYNC_REPLY_TIMEOUT_S,
        queue_size: int = 32,
        on_raw: RawTap | None = None,
    ) -> None:
        self.url = url
        self._endpoint = parse_url(url)
        if host_baud and host_baud not in arcos.BAUD_TO_CODE:
            raise ValueError(f"host_baud must be 0 or one of {sorted(arcos.BAUD_TO_CODE)}, got {host_baud}")
        self._fallback_params = arcos.params_for(subclass)
        self.baud = baud
        self._start_baud = baud
        self.host_baud = host_baud
        self._max_v_cfg = max_v
        self._max_omega_cfg = max_omega
        self.command_timeout_s = command_timeout_s
        self.connect_timeout_s = connect_timeout_s
        self.silent_cycles = silent_cycles
        self.lost_timeout_s = lost_timeout_s
        self.enable_motors = enable_motors
        self.sync_timeout_s = sync_timeout_s
        self._queue_size = queue_size
        self.on_raw = on_raw  # every read and write as it happens (for recordings; must not raise)

        self.identity: arcos.RobotIdentity | None = None
        self.config: arcos.ConfigPac | None = None
        self.params = self._fallback_params
        self.max_v = max_v
        self.max_omega = max_omega
        self.sip_cycle_s = 0.1
        self.latest: Odometry | None = None
        self.last_sip: arcos.Sip | None = None
        self.bad_sips = 0
        self.dropped_odometry = 0  # odometry a slow subscriber never saw

        self._link: _Link | None = None
        self._integrator = arcos.OdometryIntegrator(self.params)
        self._replies: asyncio.Queue[bytes] = asyncio.Queue()
        self._streaming = False  # after OPEN: SIPs feed the odometry, not the reply queue
        self._opened = False
        self._closed = False
        self._failure: DeviceError | None = None
        self._subscribers: set[asyncio.Queue[Odometry | None]] = set()
        self._sip_event = asyncio.Event()
        self._tx_lock = asyncio.Lock()
        self._last_tx = 0.0
        self._last_sip_t = 0.0
        self._bad_at_last_sip = 0
        self._silence_s = silent_cycles * self.sip_cycle_s
        self._silent = False  # no SIP for silent_cycles: the robot is held at zero until they return
        self._pulse_s = REFRESH_S
        self._setpoint = (0, 0)  # (mm/s, deg/s) last sent
        self._setpoint_sent_t = 0.0
        self._last_call_t = 0.0
        self._zero_refreshed = True
        self._keeper: asyncio.Task[None] | None = None
        self._stage = "not connected"
        self._motors_reported: bool | None = None

    @classmethod
    def from_config(cls, cfg: BaseConfig, *, url: str | None = None, **overrides: Any) -> P3dx:
        """A driver with the values of the config's `base` section (`url` overrides `cfg.port`)."""
        kwargs: dict[str, Any] = {
            "baud": cfg.baud,
            "host_baud": cfg.host_baud,
            "subclass": cfg.subclass,
            "max_v": cfg.max_v_m_s,
            "max_omega": cfg.max_omega_rad_s,
            "command_timeout_s": cfg.command_timeout_s,
            "connect_timeout_s": cfg.connect_timeout_s,
            "lost_timeout_s": cfg.sip_lost_timeout_s,
        }
        kwargs.update(overrides)
        return cls(url if url is not None else cfg.port, **kwargs)

    # ------------------------------------------------------------------ lifecycle

    async def __aenter__(self) -> P3dx:
        await self.connect()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def connect(self) -> None:
        """Open the link and the robot; raises DeviceTimeout/DeviceLost/DeviceError saying why not.

        A driver connects once: after a failure or `close()`, make a new one (the daemon does).
        """
        if self._link is not None or self._closed:
            raise DeviceLost(f"P3-DX at {self.url}: this driver was already used; create a new P3dx")
        with log.bind(device="p3dx", url=self.url):
            try:
                async with asyncio.timeout(self.connect_timeout_s):
                    await self._connect()
            except DeviceError:
                await self._abort_connect()
                raise
            except TimeoutError:
                stage = self._stage
                await self._abort_connect()
                raise DeviceTimeout(
                    f"P3-DX at {self.url}: no complete handshake within {self.connect_timeout_s:g} s "
                    f"(stuck at {stage})"
                ) from None
            except BaseException:
                await self._abort_connect()
                raise
        self._keeper = asyncio.create_task(self._keep(), name=f"p3dx-keeper {self.url}")
        _log.info(
            "P3-DX connected",
            url=self.url,
            name=self.identity.name if self.identity else None,
            subclass=self.params.subclass,
            baud=self.baud if self._endpoint.kind == "serial" else None,
            motors=self.latest.motors_enabled if self.latest else None,
        )

    async def _connect(self) -> None:
        self._stage = "opening the link"
        await self._open_link()
        self.identity = await self._sync()
        self._choose_params(self.identity.subclass)
        await asyncio.sleep(0.1)  # ARIA waits a cycle between SYNC2 and OPEN
        self._stage = "OPEN"
        self._streaming = True
        self._opened = True
        self._last_sip_t = time.monotonic()
        await self._send(arcos.encode(Command.OPEN))
        self._stage = "CONFIG"
        await self._send(arcos.encode(Command.CONFIG, 1))
        self.config = await self._wait_config()
        self._apply_config()
        self._stage = "the first SIP"
        await self._wait_sip(
            lambda sip: True, max(1.0, 5 * self.sip_cycle_s), "sends no SIPs after OPEN", error=DeviceTimeout
        )
        if self.host_baud and self._endpoint.kind == "serial":
            await self._switch_baud()
        self._stage = "ENABLE"
        await self._send(arcos.encode(Command.STOP))  # an old setpoint must not come back with the power
        if self.enable_motors:
            await self._send(arcos.encode(Command.ENABLE, 1))
            await self._wait_sip(
                lambda sip: sip.motors_enabled,
                max(0.5, 5 * self.sip_cycle_s),
                "did not enable its motors (FLAGS bit 0 stays clear)",
                estop_hint=True,
            )
        self._last_call_t = time.monotonic()
        self._stage = "connected"

    async def _abort_connect(self) -> None:
        with contextlib.suppress(Exception):
            await self.close()

    async def close(self) -> None:
        """STOP, ENABLE 0, CLOSE (when the link still works), then close the link. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._keeper is not None:
            self._keeper.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._keeper
            self._keeper = None
        link = self._link
        if link is not None and link.usable and self._opened:
            try:
                async with asyncio.timeout(1.0), self._tx_lock:
                    for packet in (
                        arcos.encode(Command.STOP),
                        arcos.encode(Command.ENABLE, 0),
                        arcos.encode(Command.CLOSE),
                    ):
                        await self._write_paced(packet)
                    await asyncio.sleep(COMMAND_GAP_S)
            except (TimeoutError, DeviceError) as err:
                _log.warning("P3-DX: could not close the robot cleanly", url=self.url, error=str(err))
        self._wake_all()
        if link is not None and link.transport is not None:
            link.transport.close()
            try:
                async with asyncio.timeout(2.0):
                    await link.closed
            except TimeoutError:
                _log.warning("P3-DX: the link did not close in time", url=self.url)
        self._stage = "closed"

    # ------------------------------------------------------------------ public API

    @property
    def connected(self) -> bool:
        return self._stage == "connected" and self._failure is None and not self._closed

    @property
    def failure(self) -> DeviceError | None:
        return self._failure

    @property
    def framer_stats(self) -> dict[str, int]:
        f = self._link.framer if self._link is not None else arcos.Framer()
        return {
            "packets": f.packets,
            "bad_checksum": f.bad_checksum,
            "bad_count": f.bad_count,
            "expired": f.expired,
            "garbage_bytes": f.garbage_bytes,
        }

    async def odometry(self) -> AsyncIterator[Odometry]:
        """One `Odometry` per SIP, as it arrives; raises the driver's failure, ends on `close()`."""
        self._check()
        queue: asyncio.Queue[Odometry | None] = asyncio.Queue(maxsize=self._queue_size)
        self._subscribers.add(queue)
        try:
            while True:
                try:
                    async with asyncio.timeout(self._lost_s + 2 * KEEPER_PERIOD_S):
                        item = await queue.get()
                except TimeoutError:
                    self._check()
                    raise self._silence_error(time.monotonic()) from None
                if item is None:
                    if self._failure is not None:
                        raise self._failure
                    return
                yield item
        finally:
            self._subscribers.discard(queue)

    async def set_velocity(self, v: float, omega: float) -> tuple[float, float]:
        """Command v (m/s, forward) and ω (rad/s, counter-clockwise), clamped to the limits.

        Returns what was commanded after clamping and ARCOS's quantisation (1 mm/s, 1 °/s).
        """
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise ValueError(f"velocity must be finite, got v={v}, omega={omega}")
        self._check()
        if self._silent:
            v = omega = 0.0  # no SIP, no motion: the robot is not seen
        v_c = max(-self.max_v, min(self.max_v, v))
        w_c = max(-self.max_omega, min(self.max_omega, omega))
        target = (round(v_c * 1000.0), round(math.degrees(w_c)))
        now = time.monotonic()
        self._last_call_t = now
        if target != self._setpoint or now - self._setpoint_sent_t > REFRESH_S:
            async with self._tx_lock:
                await self._send_setpoint(target)
        return target[0] / 1000.0, math.radians(target[1])

    async def stop(self) -> None:
        """STOP: decelerate to zero (the motors stay enabled). Sent even after a failure if possible."""
        await self._send_stop(Command.STOP)

    async def e_stop(self) -> None:
        """E_STOP: stop at once, ignoring the deceleration setting."""
        await self._send_stop(Command.E_STOP)

    def reset_odometry(self, pose: Pose2D | None = None) -> None:
        """From the next SIP on, the pose counts from `pose` (default the origin)."""
        self._integrator.reset(pose)

    # ------------------------------------------------------------------ the link

    async def _open_link(self) -> None:
        loop = asyncio.get_running_loop()
        ep = self._endpoint
        link = _Link(self)
        self._link = link
        try:
            if ep.kind == "tcp":
                await loop.create_connection(lambda: link, ep.host, ep.port)
            else:
                # exclusive: flock the port, so that a second glassbot on the same port is refused
                # at open instead of both reading half of each other's packets.
                await serial_asyncio_fast.create_serial_connection(
                    loop, lambda: link, ep.device, baudrate=self.baud, exclusive=True
                )
        except OSError as err:  # serial.SerialException is an OSError too
            self._link = None
            hint = ""
            if err.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                hint = " (another program holds the port: is a second glassbot daemon running?)"
            raise DeviceLost(f"P3-DX at {self.url}: cannot open: {err}{hint}") from err
        await asyncio.sleep(0)  # let connection_made run

    def _on_packets(self, packets: list[bytes], t: float, tail: int = 0) -> None:
        """`packets` framed from a read at time `t`; `tail` bytes of the read came after the last one."""
        for packet, first_byte in zip(packets, self._first_byte_times(packets, t, tail), strict=True):
            kind = packet[3]
            if self._streaming and kind in arcos.SIP_TYPES:
                self._on_sip(packet, first_byte)
            elif kind in (arcos.PacketType.RESET_FE, arcos.PacketType.RESET_FF) and self._streaming:
                self._fail(DeviceLost(f"P3-DX at {self.url}: the robot's microcontroller reset"))
            elif self._stage != "connected":
                self._replies.put_nowait(packet)  # the handshake reads these
            else:
                _log.debug("P3-DX: packet ignored", type=f"0x{kind:02X}", size=len(packet))

    def _first_byte_times(self, packets: list[bytes], t: float, tail: int) -> list[float]:
        return first_byte_times(packets, t, tail, self.baud if self._endpoint.kind == "serial" else None)

    def _on_sip(self, packet: bytes, t: float) -> None:
        try:
            sip = arcos.parse_sip(packet)
        except arcos.ArcosError as err:
            self.bad_sips += 1
            _log.warning("P3-DX: unusable SIP dropped", error=str(err), bad_sips=self.bad_sips)
            return
        pose = self._integrator.update(sip)
        v, omega = self._integrator.velocities(sip)
        cfg = self.config
        n_front = cfg.front_bumps if cfg is not None and cfg.front_bumps is not None else None
        n_rear = cfg.rear_bumps if cfg is not None and cfg.rear_bumps is not None else None
        odo = Odometry(
            pose=pose,
            v=v,
            omega=omega,
            stamp=t,
            motors_enabled=sip.motors_enabled,
            stalled=sip.stalled,
            bumpers=sip.front_bumpers(self.params.front_bumpers if n_front is None else n_front)
            + sip.rear_bumpers(self.params.rear_bumpers if n_rear is None else n_rear),
            battery_v=sip.battery_volts,
        )
        if self._motors_reported is True and not sip.motors_enabled and self._stage == "connected":
            why = "the STOP button is pressed" if sip.estop_pressed else "FLAGS bit 0 cleared"
            _log.warning("P3-DX: motors disabled by the robot", reason=why)
        self._motors_reported = sip.motors_enabled
        if self._silent:
            self._silent = False
            _log.warning("P3-DX: SIPs again; the session goes on", silent_s=round(t - self._last_sip_t, 2))
        self.last_sip = sip
        self.latest = odo
        self._last_sip_t = t
        self._bad_at_last_sip = self._link.framer.dropped if self._link is not None else 0
        self._sip_event.set()
        for queue in self._subscribers:
            if queue.full():
                queue.get_nowait()
                self.dropped_odometry += 1
            queue.put_nowait(odo)

    def _on_lost(self, exc: Exception | None) -> None:
        if self._closed:
            return
        cause = str(exc) if exc is not None else "closed by the other end"
        self._fail(DeviceLost(f"P3-DX at {self.url}: link lost: {cause}"), stop_robot=False)

    def _fail(self, err: DeviceError, *, stop_robot: bool = True) -> None:
        if self._failure is not None or self._closed:
            return
        self._failure = err
        _log.error("P3-DX failed", url=self.url, error=str(err))
        link = self._link
        if stop_robot and not self._silent and link is not None and link.usable and self._opened:
            assert link.transport is not None
            stop = arcos.encode(Command.STOP)
            link.transport.write(stop)  # best effort, unpaced: it may be the last byte
            if self.on_raw is not None:
                self.on_raw("tx", stop, time.monotonic())
        self._wake_all()

    def _wake_all(self) -> None:
        for queue in self._subscribers:
            if queue.full():
                queue.get_nowait()
            queue.put_nowait(None)
        self._replies.put_nowait(b"")
        self._sip_event.set()

    def _check(self) -> None:
        if self._failure is not None:
            raise self._failure
        if self._closed:
            raise DeviceLost(f"P3-DX at {self.url}: the driver is closed")
        if self._link is None:
            raise DeviceLost(f"P3-DX at {self.url}: not connected")

    @property
    def _lost_s(self) -> float:
        return max(self._silence_s, self.lost_timeout_s)

    def _silence_error(self, now: float) -> DeviceTimeout:
        age = now - self._last_sip_t
        link = self._link
        bad = (link.framer.dropped - self._bad_at_last_sip) if link is not None else 0
        if bad:
            cause = f"{bad} corrupt packets dropped meanwhile (bad checksum or framing; check cable and baud)"
        else:
            cause = "nothing valid arrived (robot off, cable unplugged, or SIPs stopped)"
        return DeviceTimeout(
            f"P3-DX at {self.url}: no SIP for {age:.2f} s (over {self._lost_s:g} s): {cause}"
        )

    # ------------------------------------------------------------------ sending

    async def _write_paced(self, packet: bytes) -> None:
        """Write one packet at least COMMAND_GAP_S after the previous one. Hold `_tx_lock`."""
        wait = self._last_tx + COMMAND_GAP_S - time.monotonic()
        if wait > 0:
            await asyncio.sleep(wait)
        link = self._link
        if link is None or not link.usable:
            raise self._failure or DeviceLost(f"P3-DX at {self.url}: the link is closed")
        assert link.transport is not None
        link.transport.write(packet)
        self._last_tx = time.monotonic()
        if self.on_raw is not None:
            self.on_raw("tx", packet, self._last_tx)

    async def _send(self, *packets: bytes) -> None:
        async with self._tx_lock:
            for packet in packets:
                await self._write_paced(packet)

    async def _send_setpoint(self, target: tuple[int, int]) -> None:
        """VEL then RVEL, paced. Hold `_tx_lock`."""
        await self._write_paced(arcos.encode(Command.VEL, target[0]))
        await self._write_paced(arcos.encode(Command.RVEL, target[1]))
        self._setpoint = target
        self._setpoint_sent_t = time.monotonic()
        self._zero_refreshed = target != (0, 0)

    async def _send_stop(self, command: int) -> None:
        link = self._link
        if link is None or not link.usable:
            raise self._failure or DeviceLost(f"P3-DX at {self.url}: not connected, cannot stop")
        async with self._tx_lock:
            await self._write_paced(arcos.encode(command))
            self._setpoint = (0, 0)
            self._setpoint_sent_t = time.monotonic()
            self._zero_refreshed = True

    # ------------------------------------------------------------------ connecting

    async def _next_reply(self, within: float) -> bytes | None:
        """The next non-SIP packet (any packet before OPEN); None when `within` seconds pass first."""
        try:
            async with asyncio.timeout(within):
                packet = await self._replies.get()
        except TimeoutError:
            return None
        if not packet:  # the wake-up of a failure
            self._check()
            raise DeviceLost(f"P3-DX at {self.url}: the link closed during {self._stage}")
        return packet

    def _clear_replies(self) -> None:
        while not self._replies.empty():
            if not self._replies.get_nowait():
                self._check()

    async def _sync(self) -> arcos.RobotIdentity:
        silent = 0
        step = 0
        while True:
            self._stage = f"SYNC{step}"
            await self._send(arcos.encode(step))
            packet = await self._next_reply(self.sync_timeout_s)
            if packet is None:
                silent += 1
                if silent >= MAX_SILENT_SYNCS:
                    where = f"the baud rate ({self.baud})" if self._endpoint.kind == "serial" else "the port"
                    raise DeviceTimeout(
                        f"P3-DX at {self.url}: no answer to SYNC{step} after {silent} tries "
                        f"({silent * self.sync_timeout_s:g} s): is the robot switched on, the cable "
                        f"plugged in, {where} right?"
                    )
                if silent == 2 and self._endpoint.kind == "serial":
                    await self._close_at_every_baud()
                step = 0
                continue
            silent = 0
            kind = packet[3]
            if kind in arcos.SIP_TYPES:
                await self._close_half_open()
                step = 0
            elif step < 2 and packet == arcos.encode(step):
                step += 1
            elif step == 2 and kind == arcos.PacketType.SYNC2:
                try:
                    return arcos.parse_sync2(packet)
                except arcos.ArcosError as err:
                    _log.warning("P3-DX: unusable SYNC2 reply, syncing again", error=str(err))
                    step = 0
            else:
                # A late echo of an earlier try, or noise: settle, then start over.
                await asyncio.sleep(0.05)
                self._clear_replies()
                step = 0

    async def _close_half_open(self) -> None:
        """SIPs during sync: an earlier client left the robot open. CLOSE it and drain."""
        _log.warning(
            "P3-DX: robot left open by an earlier client (SIPs during sync); closing it", url=self.url
        )
        self._stage = "closing a robot left open"
        await self._send(arcos.encode(Command.CLOSE))
        last_close = time.monotonic()
        deadline = last_close + 1.0
        while time.monotonic() < deadline:
            packet = await self._next_reply(0.25)
            if packet is None:
                break  # quiet: the SIPs stopped
            if packet[3] in arcos.SIP_TYPES and time.monotonic() - last_close > 0.1:
                await self._send(arcos.encode(Command.CLOSE))
                last_close = time.monotonic()
        self._clear_replies()

    def _serial(self) -> Any:
        link = self._link
        return link.transport.get_extra_info("serial") if link is not None and link.transport else None

    async def _drain_serial(self) -> None:
        """Wait (bounded) until the serial driver has sent what we wrote (tcdrain)."""
        ser = self._serial()
        if ser is None:
            return
        with contextlib.suppress(Exception):
            async with asyncio.timeout(0.5):
                await asyncio.get_running_loop().run_in_executor(None, ser.flush)

    async def _close_at_every_baud(self) -> None:
        """A robot left open at another rate (a HOSTBAUD session that crashed) hears none of our syncs."""
        ser = self._serial()
        if ser is None:
            return
        _log.info("P3-DX: no answer; sending CLOSE at every baud rate", url=self.url)
        async with self._tx_lock:
            try:
                for rate in CLOSE_BAUDS:
                    ser.baudrate = rate
                    await self._write_paced(arcos.encode(Command.CLOSE))
                    await self._drain_serial()
                    await asyncio.sleep(0.003)
            finally:
                ser.baudrate = self.baud
        if self._link is not None:
            self._link.framer.reset()
        await asyncio.sleep(0.05)
        self._clear_replies()

    def _choose_params(self, subclass: str) -> None:
        try:
            self.params = arcos.params_for(subclass)
        except arcos.ArcosError:
            self.params = self._fallback_params
            _log.warning(
                "P3-DX: unknown robot subclass, using the configured one",
                reported=subclass,
                using=self.params.subclass,
            )
        else:
            if self.params.subclass != self._fallback_params.subclass:
                _log.warning(
                    "P3-DX: the robot's subclass differs from the config; trusting the robot",
                    reported=self.params.subclass,
                    configured=self._fallback_params.subclass,
                )
        self._integrator = arcos.OdometryIntegrator(self.params)

    async def _wait_config(self) -> arcos.ConfigPac | None:
        deadline = time.monotonic() + CONFIG_TIMEOUT_S
        while (left := deadline - time.monotonic()) > 0:
            packet = await self._next_reply(left)
            if packet is None:
                break
            if packet[3] == arcos.PacketType.CONFIG:
                try:
                    return arcos.parse_config(packet)
                except arcos.ArcosError as err:
                    _log.warning("P3-DX: unusable CONFIGpac", error=str(err))
                    return None
        _log.warning("P3-DX: no CONFIGpac; using default limits and a 100 ms SIP cycle", url=self.url)
        return None

    def _apply_config(self) -> None:
        cfg = self.config
        max_v, max_omega = self._max_v_cfg, self._max_omega_cfg
        if cfg is not None:
            for limit_mm in (cfg.trans_vel_top, cfg.trans_vel_max):
                if limit_mm:
                    max_v = min(max_v, limit_mm / 1000.0)
            for limit_deg in (cfg.rot_vel_top, cfg.rot_vel_max):
                if limit_deg:
                    max_omega = min(max_omega, math.radians(limit_deg))
            if cfg.sip_cycle:
                self.sip_cycle_s = cfg.sip_cycle / 1000.0
            if cfg.watchdog:
                self._pulse_s = min(REFRESH_S, cfg.watchdog / 4000.0)
        self.max_v, self.max_omega = max_v, max_omega
        self._silence_s = self.silent_cycles * self.sip_cycle_s

    async def _wait_sip(
        self,
        accept: Callable[[arcos.Sip], bool],
        within: float,
        complaint: str,
        *,
        error: type[DeviceError] = DeviceError,
        estop_hint: bool = False,
    ) -> None:
        """Until a SIP that `accept`s arrives; else `error` with the complaint."""
        deadline = time.monotonic() + within
        while True:
            self._check()
            sip = self.last_sip
            if sip is not None and self._sip_event.is_set() and accept(sip):
                return
            self._sip_event.clear()
            left = deadline - time.monotonic()
            if left <= 0:
                hint = ""
                if estop_hint and sip is not None and sip.estop_pressed:
                    hint = "; the robot's STOP button is pressed"
                raise error(f"P3-DX at {self.url}: the robot {complaint}{hint}")
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(left):
                    await self._sip_event.wait()

    async def _switch_baud(self) -> None:
        """HOSTBAUD, only when the CONFIGpac says AutoBaud 2 and the rate is higher ([A] L1172–1257)."""
        cfg = self.config
        ser = self._serial()
        link = self._link
        if ser is None or link is None or self.host_baud <= self.baud:
            return
        if cfg is None or cfg.autobaud != 2:
            _log.info("P3-DX: the robot does not allow a baud switch (AutoBaud != 2)", url=self.url)
            return
        self._stage = f"HOSTBAUD {self.host_baud}"
        old = self.baud
        async with self._tx_lock:
            link.framer.reset()
            await self._write_paced(arcos.encode(Command.HOSTBAUD, arcos.BAUD_TO_CODE[self.host_baud]))
            await self._drain_serial()
            await asyncio.sleep(0.01)
            ser.baudrate = self.host_baud
            link.framer.reset()
            await asyncio.sleep(0.01)
            before = link.framer.packets
            await self._write_paced(arcos.encode(Command.PULSE))
        deadline = time.monotonic() + HOSTBAUD_CONFIRM_S
        while link.framer.packets == before and time.monotonic() < deadline:
            self._sip_event.clear()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(0.05):
                    await self._sip_event.wait()
            self._check()
        if link.framer.packets > before:
            self.baud = self.host_baud
            _log.info("P3-DX: switched baud rate", url=self.url, baud=self.baud)
        else:
            ser.baudrate = old
            link.framer.reset()
            _log.warning("P3-DX: no packet at the new baud rate; staying", url=self.url, baud=old)

    # ------------------------------------------------------------------ keeping the link

    async def _keep(self) -> None:
        """Every 50 ms: the SIP silence check, the command timeout, refreshes and PULSE."""
        try:
            while self._failure is None:
                await asyncio.sleep(KEEPER_PERIOD_S)
                link = self._link
                if link is None:
                    return
                now = time.monotonic()
                link.expire_stalled(now, arcos.MAX_PACKET * 10 / self.baud + 0.1)
                silent_s = now - self._last_sip_t
                if silent_s > self._lost_s:
                    self._fail(self._silence_error(now))  # the STOP went out when the silence began
                    return
                if silent_s > self._silence_s and not self._silent:
                    self._silent = True
                    _log.warning(
                        "P3-DX: no SIP; stopping the robot and waiting for the link",
                        url=self.url,
                        silent_s=round(silent_s, 2),
                        gives_up_after_s=self._lost_s,
                    )
                    with contextlib.suppress(DeviceError):  # a closed link fails on its own
                        await self._send_stop(Command.STOP)
                await self._keep_setpoint(now)
                if time.monotonic() - self._last_tx > self._pulse_s:
                    await self._send(arcos.encode(Command.PULSE))
        except DeviceError:
            return  # already recorded by _fail; every caller sees it
        except Exception as err:
            _log.exception("P3-DX: keeper crashed")
            self._fail(DeviceError(f"P3-DX at {self.url}: internal error in the keep-alive: {err!r}"))

    async def _keep_setpoint(self, now: float) -> None:
        async with self._tx_lock:
            stale = now - self._last_call_t > self.command_timeout_s
            if self._setpoint != (0, 0) and stale:
                _log.warning(
                    "P3-DX: command timeout, no set_velocity(); stopping",
                    url=self.url,
                    silent_s=round(now - self._last_call_t, 3),
                    setpoint=self._setpoint,
                )
                await self._send_setpoint((0, 0))
            elif now - self._setpoint_sent_t > REFRESH_S and (
                self._setpoint != (0, 0) or not self._zero_refreshed
            ):
                # A fresh setpoint, or a zero sent once: re-send in case a byte was lost on the line.
                await self._send_setpoint(self._setpoint)
                if self._setpoint == (0, 0):
                    self._zero_refreshed = True
