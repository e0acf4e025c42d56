"""asyncio client for the SICK LMS100 (and LMS1xx) over TCP, speaking CoLa-A (contract: `Lms100`).

``connect()`` does what a careful start-up on a real unit needs, each step bounded by a timeout:

1. TCP connect (``connect_timeout``);
2. read the identity (``DeviceIdent``), firmware (``FirmwareVersion``) and serial (``SerialNumber``);
3. log in (``SetAccessMode``, level and password hash configurable);
4. read the scan config (``LMPscancfg``) and set it with ``mLMPsetscancfg`` when frequency or
   resolution differ (25 Hz / 0.25° by default); a refusal raises `ScanConfigError` with the status's
   meaning (e.g. 50 Hz with 0.25° is status 3);
5. set the data content (``LMDscandatacfg``: first echo, RSSI on by default, no optional blocks);
6. ``LMCstartmeas``, then poll ``STlms`` (or ``SCdevicestate`` where STlms is unknown) until the unit
   is ready for measurement, up to ``ready_timeout`` (a unit that was just powered, or whose scan
   config was just changed, needs up to ~30 s);
7. ``Run`` (leave configuration mode) and ``sEN LMDscandata 1`` (stream).

One reader task cuts the byte stream into telegrams. Streamed ``sSN LMDscandata`` scans go to a
bounded queue; when the consumer is slow the oldest scan is dropped and counted. Replies are matched
to the one pending request by command name (so a scan is never taken for a reply); ``sFA`` raises
`ColaError` with SICK's name of the code. ``scans()`` yields `LaserScan` in the robot frame, stamped
with host monotonic time of the first beam: the device's µs counter mapped by a fit over recent scans
(`TickClock`), across the 32-bit wrap. Gaps in the scan and telegram counters are counted in
`stats`.

Failure policy: the driver does NOT reconnect. A closed socket, a peer that speaks CoLa-B, or no
scan for ``stale_timeout`` fails the instance fast with `DeviceLost`, `DialectError` or
`DeviceTimeout` (raised from ``scans()`` and from any pending request), and it stays failed. The
daemon owns reconnecting: it closes the instance, waits with capped backoff (`SafetyConfig
.reconnect_initial_s` … ``reconnect_max_s``; SICK asks for patience after a power cycle) while the
robot is held still, and builds a new `Lms100`, which redoes the whole start-up: settings not saved
to EEPROM are gone after a reboot. ``close()`` stops streaming and measuring (``sEN LMDscandata 0``,
``LMCstopmeas``) when the link still works, within ``close_timeout``.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass, replace
from types import TracebackType
from typing import Any, Self

from glassbot import log
from glassbot.config import LidarConfig
from glassbot.drivers import cola_a
from glassbot.drivers.cola_a import AsciiReader, Telegram, dec_token, frame
from glassbot.drivers.sopas import (
    DEVICE_STATES,
    REPLY_KIND,
    SCANCFG_STATUS,
    STLMS_READY,
    STLMS_STATES,
    ColaError,
    DialectError,
    ScanTelegram,
    TelegramError,
)
from glassbot.drivers.tick_clock import TickClock
from glassbot.errors import DeviceError, DeviceLost, DeviceTimeout
from glassbot.types import LaserScan, RawTap

_log = log.get_logger(__name__)

__all__ = [
    "ColaError",
    "DeviceInfo",
    "DialectError",
    "Lms100",
    "Lms100Stats",
    "LoginError",
    "ScanConfig",
    "ScanConfigError",
]

COLA_A_PORT = 2111
COLA_B_PORT = 2112


class ScanConfigError(DeviceError):
    """``mLMPsetscancfg`` answered a non-zero status."""

    def __init__(self, status: int, requested: str) -> None:
        self.status = status
        self.meaning = SCANCFG_STATUS.get(status, "unknown status")
        super().__init__(f"the scanner refused the scan config {requested}: status {status} ({self.meaning})")


class LoginError(DeviceError):
    """``SetAccessMode`` answered 0: wrong level or password hash."""


@dataclass(frozen=True, slots=True)
class ScanConfig:
    """``LMPscancfg`` in device units."""

    frequency: int  # 1/100 Hz
    resolution: int  # 1/10000 degree
    start: int  # 1/10000 degree, device frame (90° = ahead)
    stop: int
    sectors: int = 1

    @property
    def frequency_hz(self) -> float:
        return self.frequency / 100.0

    @property
    def resolution_deg(self) -> float:
        return self.resolution / 10000.0

    @property
    def start_deg(self) -> float:
        return self.start / 10000.0

    @property
    def stop_deg(self) -> float:
        return self.stop / 10000.0

    @property
    def beams(self) -> int:
        return (self.stop - self.start) // self.resolution + 1 if self.resolution else 0

    def __str__(self) -> str:
        return (
            f"{self.frequency_hz:g} Hz, {self.resolution_deg:g}°, "
            f"{self.start_deg:g}° … {self.stop_deg:g}° ({self.beams} beams)"
        )


@dataclass(frozen=True, slots=True)
class DeviceInfo:
    ident_name: str
    ident_version: str
    firmware: str
    serial: str
    scan_config: ScanConfig
    state: int | None  # STlms; 7 = ready for measurement
    temperature_ok: bool | None
    device_state: int | None  # SCdevicestate; 1 = ready

    @property
    def state_name(self) -> str:
        return "unknown" if self.state is None else STLMS_STATES.get(self.state, "unknown")

    @property
    def device_state_name(self) -> str:
        return "unknown" if self.device_state is None else DEVICE_STATES.get(self.device_state, "unknown")


@dataclass(slots=True)
class Lms100Stats:
    scans: int = 0  # scans put in the queue
    dropped: int = 0  # oldest scans dropped because the consumer was slow
    scans_missed: int = 0  # gaps in the device's scan counter (it scanned, but did not send)
    telegrams_missed: int = 0  # gaps in the telegram counter
    duplicates: int = 0  # the same telegram twice
    counter_resets: int = 0  # counters that went back (the device restarted them)
    malformed: int = 0  # telegrams that did not parse, dropped
    unexpected: int = 0  # replies nobody asked for (e.g. after a timeout)
    events_ignored: int = 0  # sSN events other than scans
    garbage_bytes: int = 0  # bytes outside any telegram
    discarded_frames: int = 0  # frames cut short or overlong
    clock_resets: int = 0  # device clock jumps (restart of the tick-to-host fit)


@dataclass(slots=True)
class _Pending:
    kind: str
    name: str
    request: str
    future: asyncio.Future[tuple[Telegram, bytes, float]]


_SENTINEL = None


class Lms100:
    """One connection to one LMS1xx. Not reusable: after `close()` or a failure, make a new one.

    Keywords: the wanted ``scan_frequency_hz`` (25/50) and ``angular_resolution_deg`` (0.25/0.5),
    ``rssi`` (16-bit remission as `LaserScan.intensities`), ``access_level``/``password_hash`` for
    ``SetAccessMode``; timeouts in seconds: ``connect_timeout``, ``request_timeout`` (each answer),
    ``ready_timeout`` (until STlms 7), ``stale_timeout`` (no scan for this long fails the link;
    default 10 scan periods, at least 0.5 s), ``close_timeout``; ``ready_poll_interval`` between
    STlms polls; ``queue_size`` scans kept for a slow consumer; ``measure=False`` connects, reads the
    identity and scan config and changes nothing (for `info` and `poll_scan`); ``stop_on_close=False``
    leaves the unit measuring when closing (streaming is always stopped); ``on_raw`` sees every read
    and write as it happens (`glassbot.types.RawTap`, for recordings; it must not raise).
    """

    def __init__(
        self,
        host: str,
        port: int = COLA_A_PORT,
        *,
        scan_frequency_hz: int = 25,
        angular_resolution_deg: float = 0.25,
        rssi: bool = True,
        access_level: int = 3,
        password_hash: str = "F4724744",
        connect_timeout: float = 5.0,
        request_timeout: float = 5.0,
        ready_timeout: float = 40.0,
        ready_poll_interval: float = 0.5,
        stale_timeout: float | None = None,
        queue_size: int = 8,
        measure: bool = True,
        stop_on_close: bool = True,
        close_timeout: float = 1.0,
        on_raw: RawTap | None = None,
    ) -> None:
        if scan_frequency_hz not in (25, 50):
            raise ValueError(f"scan_frequency_hz must be 25 or 50, got {scan_frequency_hz}")
        if angular_resolution_deg not in (0.25, 0.5):
            raise ValueError(f"angular_resolution_deg must be 0.25 or 0.5, got {angular_resolution_deg}")
        if queue_size < 1:
            raise ValueError("queue_size must be at least 1")
        self.host = host
        self.port = port
        self._frequency = scan_frequency_hz * 100
        self._resolution = round(angular_resolution_deg * 10000)
        self._rssi = rssi
        self._access_level = access_level
        self._password_hash = password_hash
        self._connect_timeout = connect_timeout
        self._request_timeout = request_timeout
        self._ready_timeout = ready_timeout
        self._ready_poll = ready_poll_interval
        self._stale_timeout = stale_timeout
        self._measure = measure
        self._stop_on_close = stop_on_close
        self._close_timeout = close_timeout
        self._on_raw = on_raw

        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None
        self._task: asyncio.Task[None] | None = None
        self._framer = cola_a.Framer()
        self._lock = asyncio.Lock()
        self._pending: _Pending | None = None
        self._queue: asyncio.Queue[LaserScan | None] = asyncio.Queue(maxsize=queue_size)
        self._failure: DeviceError | None = None
        self._closed = False
        self._closing = False
        self._streaming = False
        self._measuring = False
        self._replies = 0
        self._clock = TickClock()
        self._last_counters: tuple[int, int] | None = None
        self._stats = Lms100Stats()
        self._ident = ("", "")
        self._firmware = ""
        self._serial = ""
        self._scan_config: ScanConfig | None = None

    @classmethod
    def from_config(cls, cfg: LidarConfig, **overrides: Any) -> Lms100:
        """An instance with the values of the config's ``lidar`` section (keywords override them)."""
        kwargs: dict[str, Any] = {
            "scan_frequency_hz": cfg.scan_frequency_hz,
            "angular_resolution_deg": cfg.angular_resolution_deg,
            "rssi": cfg.rssi,
            "access_level": cfg.access_level,
            "password_hash": cfg.password_hash,
            "connect_timeout": cfg.connect_timeout_s,
            "request_timeout": cfg.request_timeout_s,
            "ready_timeout": cfg.ready_timeout_s,
        }
        kwargs.update(overrides)
        host = kwargs.pop("host", cfg.host)
        port = kwargs.pop("port", cfg.port)
        return cls(host, port, **kwargs)

    # ------------------------------------------------------------------------------------------
    # Public API

    @property
    def where(self) -> str:
        return f"LMS100 at {self.host}:{self.port}"

    @property
    def stats(self) -> Lms100Stats:
        """A snapshot of the counters."""
        return replace(
            self._stats,
            garbage_bytes=self._framer.garbage_bytes,
            discarded_frames=self._framer.discarded_frames,
            clock_resets=self._clock.resets,
        )

    @property
    def scan_config(self) -> ScanConfig | None:
        return self._scan_config

    @property
    def stale_timeout(self) -> float:
        """No scan for this long means the link or the scanner is dead."""
        if self._stale_timeout is not None:
            return self._stale_timeout
        frequency = self._scan_config.frequency if self._scan_config else self._frequency
        return max(10 * 100.0 / frequency, 0.5)

    async def __aenter__(self) -> Self:
        await self.connect()
        return self

    async def __aexit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()

    async def connect(self) -> None:
        """Connect and run the start-up sequence (the module docstring lists it)."""
        if self._writer is not None or self._closed or self._closing:
            raise RuntimeError("an Lms100 connects once; make a new one to reconnect")
        try:
            async with asyncio.timeout(self._connect_timeout):
                self._reader, self._writer = await asyncio.open_connection(self.host, self.port)
        except TimeoutError:
            raise DeviceTimeout(
                f"{self.where}: no TCP connection within {self._connect_timeout:g} s"
            ) from None
        except OSError as err:
            raise DeviceLost(f"{self.where}: cannot connect: {err.strerror or err}") from None
        sock = self._writer.get_extra_info("socket")
        if sock is not None:
            # A peer that vanishes (power cut, cable) is noticed even when no request is pending;
            # requests are tiny and each waits for its answer: do not let Nagle hold them back.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE, 1)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._task = asyncio.create_task(self._read_loop(), name=f"lms100-reader {self.host}:{self.port}")
        try:
            await self._start_up()
        except BaseException:
            await self._teardown(DeviceLost(f"{self.where}: start-up failed"))
            raise

    async def close(self) -> None:
        """Stop streaming and measuring (if the link still works), then close. Idempotent, bounded."""
        if self._closing or self._closed:
            return
        self._closing = True
        if self._writer is None:
            self._closed = True
            return
        if self._failure is None and (self._streaming or self._measuring):
            try:
                async with asyncio.timeout(self._close_timeout):
                    if self._streaming:
                        await self._expect("sEN", "LMDscandata", b"0", answer=0)
                        self._streaming = False
                    if self._measuring and self._stop_on_close:
                        await self._login()
                        await self._expect("sMN", "LMCstopmeas", answer=0)
                        self._measuring = False
            except (DeviceError, TimeoutError) as err:
                _log.warning("lms100 did not stop cleanly", host=self.host, port=self.port, error=str(err))
        await self._teardown(None)

    async def scans(self) -> AsyncIterator[LaserScan]:
        """Scans as they stream, oldest first; ends quietly after `close()`.

        Raises `DeviceTimeout` when none comes for `stale_timeout`, `DeviceLost` when the link
        closes, `DialectError` when the peer speaks CoLa-B; the instance stays failed after that.
        """
        if not self._streaming and self._failure is None and not self._closed:
            raise RuntimeError("not streaming: connect() first (with measure=True)")
        while True:
            if self._queue.empty():
                if self._failure is not None:
                    raise self._failure
                if self._closed:
                    return
            timeout = self.stale_timeout
            try:
                async with asyncio.timeout(timeout):
                    item = await self._queue.get()
            except TimeoutError:
                period = 100.0 / (self._scan_config.frequency if self._scan_config else self._frequency)
                err = DeviceTimeout(
                    f"{self.where}: no scan for {timeout:.2f} s ({timeout / period:.0f} scan periods); "
                    "the link or the scanner is down"
                )
                self._fail(err)
                raise err from None
            if item is _SENTINEL:
                if self._closed and self._failure is None:
                    return
                assert self._failure is not None
                raise self._failure
            yield item

    async def poll_scan(self) -> LaserScan:
        """One scan on request (``sRN LMDscandata``): the last one the device measured."""
        _tel, payload, received = await self._request("sRN", "LMDscandata")
        return self._to_scan(cola_a.parse_scan_telegram(payload), received)

    async def info(self) -> DeviceInfo:
        """Identity, firmware, serial, scan config and state, read now."""
        cfg = await self.read_scan_config()
        state, temperature_ok = await self._stlms()
        try:
            device_state: int | None = await self._read_uint("SCdevicestate")
        except ColaError:
            device_state = None
        return DeviceInfo(
            ident_name=self._ident[0],
            ident_version=self._ident[1],
            firmware=self._firmware,
            serial=self._serial,
            scan_config=cfg,
            state=state,
            temperature_ok=temperature_ok,
            device_state=device_state,
        )

    async def read_scan_config(self) -> ScanConfig:
        tel, _, _ = await self._request("sRN", "LMPscancfg")
        r = tel.reader()
        freq = r.uint("scan frequency", 32)
        sectors = r.uint("number of sectors", 16)
        res = r.uint("angular resolution", 32)
        start = r.sint("start angle", 32)
        stop = r.sint("stop angle", 32)
        return ScanConfig(freq, res, start, stop, sectors)

    async def command(
        self, kind: str, name: str, *params: bytes, reply_timeout: float | None = None
    ) -> Telegram:
        """Any request (``kind`` sRN/sWN/sMN/sEN, params as CoLa-A tokens) → its answer."""
        tel, _, _ = await self._request(kind, name, *params, reply_timeout=reply_timeout)
        return tel

    # ------------------------------------------------------------------------------------------
    # Start-up

    async def _start_up(self) -> None:
        ident = (await self.command("sRN", "DeviceIdent")).reader()
        self._ident = (ident.string("device name"), ident.string("device version"))
        self._firmware = await self._read_string("FirmwareVersion")
        self._serial = await self._read_string("SerialNumber")
        if not self._measure:
            self._scan_config = await self.read_scan_config()
            _log.info("lms100 connected", host=self.host, port=self.port, device=self._ident[0])
            return
        await self._login()
        cfg = await self.read_scan_config()
        if (cfg.frequency, cfg.resolution) != (self._frequency, self._resolution):
            cfg = await self._set_scan_config(cfg)
        self._scan_config = cfg
        await self._expect(
            "sWN",
            "LMDscandatacfg",
            *self._data_config_tokens(),
        )
        await self._expect("sMN", "LMCstartmeas", answer=0)
        self._measuring = True
        await self._wait_ready()
        await self._expect("sMN", "Run", answer=1)
        await self._expect("sEN", "LMDscandata", b"1", answer=1)
        self._streaming = True
        _log.info(
            "lms100 streaming",
            host=self.host,
            port=self.port,
            device=self._ident[0],
            firmware=self._firmware,
            serial=self._serial,
            scan_config=str(cfg),
        )

    def _data_config_tokens(self) -> tuple[bytes, ...]:
        # echo 1 (+ reserved 00), remission on/off, remission 16 bit, unit 0, encoder 00 00,
        # position, device name, comment, time: off; every scan.
        return (b"01", b"00", b"1" if self._rssi else b"0", b"1", b"0", b"00", b"00") + (b"0",) * 4 + (b"+1",)

    async def _login(self) -> None:
        tel = await self.command(
            "sMN", "SetAccessMode", b"%02X" % self._access_level, self._password_hash.encode("ascii")
        )
        if tel.reader().uint("SetAccessMode result", 8) != 1:
            raise LoginError(
                f"{self.where}: login refused at access level {self._access_level} "
                f"(password hash {self._password_hash}); check lidar.access_level and lidar.password_hash"
            )

    async def _set_scan_config(self, current: ScanConfig) -> ScanConfig:
        wanted = f"{self._frequency / 100:g} Hz / {self._resolution / 10000:g}°"
        tel = await self.command(
            "sMN",
            "mLMPsetscancfg",
            dec_token(self._frequency),
            dec_token(1),
            dec_token(self._resolution),
            dec_token(current.start),
            dec_token(current.stop),
        )
        r = tel.reader()
        status = r.uint("mLMPsetscancfg status", 8)
        if status != 0:
            raise ScanConfigError(status, wanted)
        cfg = ScanConfig(
            frequency=r.uint("scan frequency", 32),
            sectors=r.uint("number of sectors", 16),
            resolution=r.uint("angular resolution", 32),
            start=r.sint("start angle", 32),
            stop=r.sint("stop angle", 32),
        )
        _log.info("lms100 scan config set", host=self.host, port=self.port, scan_config=str(cfg))
        return cfg

    async def _wait_ready(self) -> None:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self._ready_timeout
        while True:
            state, _ = await self._stlms()
            if state is None:  # a model without STlms: fall back to SCdevicestate
                ready = await self._read_uint("SCdevicestate") == 1
                what = "SCdevicestate not ready"
            else:
                ready = state == STLMS_READY
                what = f"STlms {state} ({STLMS_STATES.get(state, 'unknown')})"
            if ready:
                return
            remaining = deadline - loop.time()
            if remaining <= 0:
                raise DeviceTimeout(
                    f"{self.where}: not ready for measurement within {self._ready_timeout:g} s (last {what})"
                )
            await asyncio.sleep(min(self._ready_poll, remaining))

    async def _stlms(self) -> tuple[int | None, bool | None]:
        try:
            tel = await self.command("sRN", "STlms")
        except ColaError:
            return None, None
        r = tel.reader()
        state = r.uint("STlms status", 16)
        temperature_ok = None if r.at_end else r.uint("STlms temperature flag", 8) == 0
        return state, temperature_ok

    async def _read_string(self, name: str) -> str:
        return (await self.command("sRN", name)).reader().string(name)

    async def _read_uint(self, name: str) -> int:
        return (await self.command("sRN", name)).reader().uint(name, 32)

    async def _expect(self, kind: str, name: str, *params: bytes, answer: int | None = None) -> None:
        """A request whose answer must be the number `answer` (None: any answer)."""
        tel = await self.command(kind, name, *params)
        if answer is None:
            return
        r = AsciiReader(tel.args)
        got = r.uint(f"{name} result", 32)
        if got != answer:
            raise DeviceError(f"{self.where}: '{kind} {name}' answered {got}, expected {answer}")

    # ------------------------------------------------------------------------------------------
    # Requests and the reader task

    async def _request(
        self, kind: str, name: str, *params: bytes, reply_timeout: float | None = None
    ) -> tuple[Telegram, bytes, float]:
        reply_kind = REPLY_KIND.get(kind)
        if reply_kind is None:
            raise ValueError(f"not a request kind: {kind!r} (sRN, sWN, sMN or sEN)")
        request = f"{kind} {name}"
        timeout = self._request_timeout if reply_timeout is None else reply_timeout
        async with self._lock:
            self._check_link()
            assert self._writer is not None
            future: asyncio.Future[tuple[Telegram, bytes, float]] = asyncio.get_running_loop().create_future()
            self._pending = _Pending(reply_kind, name, request, future)
            try:
                async with asyncio.timeout(timeout):
                    data = frame(cola_a.encode_command(kind, name, *params))
                    self._writer.write(data)
                    if self._on_raw is not None:
                        self._on_raw("tx", data, time.monotonic())
                    await self._writer.drain()
                    return await future
            except TimeoutError:
                hint = ""
                if self._replies == 0:
                    hint = (
                        f"; nothing at all came back: is this an LMS1xx on its CoLa-A port "
                        f"({COLA_A_PORT} by default)? A port switched to CoLa-B ignores CoLa-A requests; "
                        "'sWN EIHstCola 0' (e.g. from SOPAS ET) switches it back"
                    )
                raise DeviceTimeout(
                    f"{self.where}: no answer to '{request}' within {timeout:g} s{hint}"
                ) from None
            except OSError as err:
                lost = DeviceLost(f"{self.where}: connection lost: {err.strerror or err}")
                self._fail(lost)
                raise lost from None
            finally:
                self._pending = None

    def _check_link(self) -> None:
        if self._failure is not None:
            raise self._failure
        if self._closed or self._writer is None:
            raise DeviceLost(f"{self.where}: not connected")

    async def _read_loop(self) -> None:
        assert self._reader is not None
        try:
            while True:
                data = await self._reader.read(65536)
                if not data:
                    raise DeviceLost(f"{self.where}: the scanner closed the connection")
                received = time.monotonic()
                if self._on_raw is not None:
                    self._on_raw("rx", data, received)
                for payload in self._framer.feed(data):
                    self._dispatch(payload, received)
                if self._framer.cola_b_seen:
                    raise DialectError(self._dialect_message())
        except DeviceError as err:
            self._fail(err)
        except OSError as err:
            self._fail(DeviceLost(f"{self.where}: connection lost: {err.strerror or err}"))
        except Exception as err:  # a bug here must not leave callers waiting forever
            _log.exception("lms100 reader crashed", host=self.host, port=self.port)
            self._fail(DeviceError(f"{self.where}: internal error in the reader: {err!r}"))

    def _dialect_message(self) -> str:
        return (
            f"{self.where} answers in CoLa-B (binary), but glassbot speaks CoLa-A (ASCII). "
            f"On the LMS1xx port {COLA_A_PORT} is CoLa-A and {COLA_B_PORT} CoLa-B by default; another "
            "driver (sick_scan_xd) may have switched this port to binary. Point lidar.port at the CoLa-A "
            "port, or switch this one back with 'sWN EIHstCola 0' and save with 'sMN mEEwriteall' "
            "(SOPAS ET does the same)."
        )

    def _dispatch(self, payload: bytes, received: float) -> None:
        if payload.startswith(b"sSN "):
            if payload.startswith(b"sSN LMDscandata "):
                self._on_scan(payload, received)
            else:
                self._stats.events_ignored += 1
            return
        try:
            tel = cola_a.parse_telegram(payload)
        except TelegramError as err:
            self._stats.malformed += 1
            _log.warning("lms100 malformed telegram dropped", host=self.host, error=str(err))
            return
        self._replies += 1
        pending = self._pending
        if pending is not None and pending.future.done():
            pending = None
        if tel.kind == "sFA":
            if pending is None:
                self._stats.unexpected += 1
                _log.warning("lms100 sFA without a pending request", host=self.host, args=tel.args[:16])
                return
            try:
                code = cola_a.parse_sfa(tel.args)
            except TelegramError as err:
                pending.future.set_exception(err)
                return
            pending.future.set_exception(ColaError(code, pending.request))
            return
        if tel.kind == "sMA":  # method accepted; its sAN follows
            return
        if pending is not None and tel.kind == pending.kind and tel.name == pending.name:
            pending.future.set_result((tel, payload, received))
            return
        self._stats.unexpected += 1
        _log.warning("lms100 unexpected telegram", host=self.host, telegram=str(tel))

    def _on_scan(self, payload: bytes, received: float) -> None:
        try:
            telegram = cola_a.parse_scan_telegram(payload)
            if self._duplicate(telegram):
                return
            scan = self._to_scan(telegram, received)
        except TelegramError as err:
            self._stats.malformed += 1
            _log.warning("lms100 malformed scan dropped", host=self.host, error=str(err))
            return
        self._enqueue(scan)
        self._stats.scans += 1

    def _duplicate(self, t: ScanTelegram) -> bool:
        """Count counter gaps; true for a repeat of the previous telegram."""
        last = self._last_counters
        self._last_counters = (t.scan_counter, t.telegram_counter)
        if last is None:
            return False
        ds = (t.scan_counter - last[0]) & 0xFFFF
        dt = (t.telegram_counter - last[1]) & 0xFFFF
        if ds == 0 and dt == 0:
            self._stats.duplicates += 1
            return True
        if ds >= 0x8000 or dt >= 0x8000:
            self._stats.counter_resets += 1
            return False
        self._stats.scans_missed += max(ds - 1, 0)
        self._stats.telegrams_missed += max(dt - 1, 0)
        return False

    def _to_scan(self, t: ScanTelegram, received: float) -> LaserScan:
        self._clock.observe(t.transmission_us, received)
        return t.to_laser_scan(self._clock.to_host(t.generation_us))

    def _enqueue(self, item: LaserScan | None) -> None:
        q = self._queue
        if q.full() and q.get_nowait() is not _SENTINEL:
            self._stats.dropped += 1
        q.put_nowait(item)

    def _fail(self, err: DeviceError) -> None:
        if self._failure is not None:
            return
        self._failure = err
        if not (self._closed or self._closing):
            _log.error("lms100 link failed", host=self.host, port=self.port, error=str(err))
        pending = self._pending
        if pending is not None and not pending.future.done():
            pending.future.set_exception(err)
        self._streaming = False
        self._enqueue(_SENTINEL)
        if self._writer is not None:
            self._writer.close()

    async def _teardown(self, err: DeviceError | None) -> None:
        self._closed = True
        if err is not None:
            self._fail(err)
        else:
            self._enqueue(_SENTINEL)
        task, self._task = self._task, None
        if task is not None and task is not asyncio.current_task():
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        writer = self._writer
        if writer is not None:
            writer.close()
            with contextlib.suppress(OSError, TimeoutError):
                async with asyncio.timeout(self._close_timeout):
                    await writer.wait_closed()
