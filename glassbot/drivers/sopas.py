"""The SOPAS layer that CoLa-A (ASCII) and CoLa-B (binary) share. No I/O.

SICK's command set (``sRN``/``sWN``/``sMN``/``sEN`` and their answers) and the ``LMDscandata``
telegram are the same in both dialects; only how one value is written differs (hex tokens separated
by spaces in CoLa-A, fixed-width big-endian fields in CoLa-B). So the telegram body is decoded and
encoded here once, field by field, over a `BodyReader`/`BodyWriter` that each dialect implements
(`glassbot.drivers.cola_a`, `glassbot.drivers.cola_b`).

Errors:

- `TelegramError` (a `glassbot.errors.ProtocolError`, hence a `ValueError`): bytes that break the
  protocol. Its ``field`` names what was being read, its ``reason`` is one of ``missing`` (the telegram
  ended early), ``trailing`` (bytes left after the last field), ``invalid`` (not a number, wrong
  characters, wrong frame), ``overflow`` (a value too big for its field) or ``value`` (well-formed
  but meaningless, e.g. an angular step of 0).
- `ColaError` (a `glassbot.errors.DeviceError`): the device answered ``sFA <code>``; carries the code
  and SICK's name for it.
- `DialectError` (a `ProtocolError`): the peer speaks the other CoLa dialect.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from glassbot.errors import DeviceError, ProtocolError
from glassbot.types import LaserScan

UInt16Array = npt.NDArray[np.uint16]

# sFA codes (hex on the wire), after SICK's SopasBase and the LMS1xx telegram listing.
SOPAS_ERRORS: dict[int, str] = {
    0x00: "OK",
    0x01: "METHODIN_ACCESSDENIED",
    0x02: "METHODIN_UNKNOWNINDEX",
    0x03: "VARIABLE_UNKNOWNINDEX",
    0x04: "LOCALCONDITIONFAILED",
    0x05: "INVALID_DATA",
    0x06: "UNKNOWN_ERROR",
    0x07: "BUFFER_OVERFLOW",
    0x08: "BUFFER_UNDERFLOW",
    0x09: "ERROR_UNKNOWN_TYPE",
    0x0A: "VARIABLE_WRITE_ACCESSDENIED",
    0x0B: "UNKNOWN_CMD_FOR_NAMESERVER",
    0x0C: "UNKNOWN_COLA_COMMAND",
    0x0D: "METHODIN_SERVER_BUSY",
    0x0E: "FLEX_OUT_OF_BOUNDS",
    0x0F: "EVENTREG_UNKNOWNINDEX",
    0x10: "COLA_A_VALUE_OVERFLOW",
    0x11: "COLA_A_INVALID_CHARACTER",
    0x12: "OSAI_NO_MESSAGE",
    0x13: "OSAI_NO_ANSWER_MESSAGE",
    0x14: "INTERNAL",
    0x15: "HubAddressCorrupted",
    0x16: "HubAddressDecoding",
    0x17: "HubAddressAddressExceeded",
    0x18: "HubAddressBlankExpected",
    0x19: "AsyncMethodsAreSuppressed",
    0x1A: "ComplexArraysNotSupported",
}

# Request kind → the kind of its answer. `sFA` (error) can answer any of them; some devices send an
# interim `sMA` (method accepted) before the `sAN`.
REPLY_KIND: dict[str, str] = {"sRN": "sRA", "sWN": "sWA", "sMN": "sAN", "sEN": "sEA"}

# First field of the `sAN mLMPsetscancfg` answer.
SCANCFG_STATUS: dict[int, str] = {
    0: "ok",
    1: "invalid scan frequency",
    2: "invalid angular resolution",
    3: "invalid combination of scan frequency and angular resolution",
    4: "invalid scan area",
    5: "other error",
}

# `sRN STlms`, first field.
STLMS_STATES: dict[int, str] = {
    0: "undefined",
    1: "initialisation",
    2: "configuration",
    3: "idle",
    4: "rotated",
    5: "in preparation",
    6: "ready",
    7: "ready for measurement",
}
STLMS_READY = 7

# `sRN SCdevicestate`.
DEVICE_STATES: dict[int, str] = {0: "busy", 1: "ready", 2: "error", 3: "standby"}

# Second byte of the telegram's device status word.
SCAN_DEVICE_STATUS: dict[int, str] = {0: "ok", 1: "error", 2: "pollution warning", 5: "pollution error"}

Reason = Literal["missing", "trailing", "invalid", "overflow", "value"]


class TelegramError(ProtocolError):
    """A telegram that breaks the protocol; ``field`` names what was being read."""

    def __init__(self, field: str, problem: str, reason: Reason = "invalid") -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem
        self.reason: Reason = reason


class DialectError(ProtocolError):
    """The peer answers in the other CoLa dialect (binary where ASCII was expected, or back)."""


class ColaError(DeviceError):
    """The device answered ``sFA <code>``: it refused or did not understand a request."""

    def __init__(self, code: int, request: str = "") -> None:
        self.code = code
        self.name = SOPAS_ERRORS.get(code, "unknown error code")
        self.request = request
        where = f" to '{request}'" if request else ""
        super().__init__(f"the device answered sFA {code:X} ({self.name}){where}")


def sopas_error_name(code: int) -> str:
    return SOPAS_ERRORS.get(code, "unknown error code")


# ---------------------------------------------------------------------------------------------------
# The LMDscandata telegram


@dataclass(frozen=True, slots=True, eq=False)
class ScanChannel:
    """One output channel: ``DIST1``/``DIST2`` (mm), ``RSSI1``/``RSSI2`` (remission counts)."""

    name: str
    scale: float
    offset: float
    start_angle: int  # 1/10000 degree, device frame (90° = straight ahead)
    angle_step: int  # 1/10000 degree
    values: UInt16Array
    bits: Literal[8, 16] = 16


@dataclass(frozen=True, slots=True)
class Encoder:
    position: int  # ticks
    speed: int  # ticks/mm


@dataclass(frozen=True, slots=True)
class SensorPosition:
    x: float
    y: float
    z: float
    rot_x: float
    rot_y: float
    rot_z: float
    rotation_type: int  # 0 none, 1 pitch, 2 roll, 3 free
    transmit_name: int


@dataclass(frozen=True, slots=True)
class DeviceTime:
    """The device's real-time clock; 1970-01-01 unless it was set."""

    year: int
    month: int
    day: int
    hour: int
    minute: int
    second: int
    microsecond: int


@dataclass(frozen=True, slots=True)
class ScanEvent:
    kind: str  # 4 characters, e.g. "FDIN"
    encoder_position: int
    time_us: int
    angle: int  # 1/10000 degree


@dataclass(frozen=True, slots=True, eq=False)
class ScanTelegram:
    """Everything an ``sSN``/``sRA LMDscandata`` telegram says, in the device's own units."""

    version: int
    device_number: int
    serial_number: int
    device_status: tuple[int, int]
    telegram_counter: int
    scan_counter: int
    generation_us: int  # device clock (µs since power-on, 32-bit) at the scan's first beam
    transmission_us: int  # device clock when the telegram went out
    inputs: tuple[int, int]
    outputs: tuple[int, int]
    layer_angle: int  # 0 on the LMS1xx
    scan_frequency: int  # 1/100 Hz
    measurement_frequency: int  # 100 Hz (beams per second / 100)
    encoders: tuple[Encoder, ...] = ()
    channels16: tuple[ScanChannel, ...] = ()
    channels8: tuple[ScanChannel, ...] = ()
    position: SensorPosition | None = None
    device_name: str | None = None
    comment: str | None = None
    time: DeviceTime | None = None
    event: ScanEvent | None = None
    command: str = "sSN"  # sSN (streamed) or sRA (polled)

    def channel(self, name: str) -> ScanChannel | None:
        """The channel called `name` (16-bit channels first), or None."""
        for ch in (*self.channels16, *self.channels8):
            if ch.name == name:
                return ch
        return None

    @property
    def status_word(self) -> int:
        """The two status bytes as one number (``0`` = ok)."""
        return (self.device_status[0] << 8) | self.device_status[1]

    @property
    def scan_period(self) -> float:
        return 100.0 / self.scan_frequency if self.scan_frequency else 0.0

    @property
    def time_increment(self) -> float:
        return 1.0 / (self.measurement_frequency * 100.0) if self.measurement_frequency else 0.0

    def to_laser_scan(self, stamp: float = 0.0) -> LaserScan:
        """The scan in the robot frame (device angle − 90°), metres, 0.0 where there was no echo.

        `stamp` is the host time of the first beam; the codec cannot know it (see `Lms100`).
        Raises `TelegramError` when there is no DIST1 channel or the channels disagree.
        """
        dist = self.channel("DIST1")
        if dist is None:
            raise TelegramError("DIST1", "the telegram has no DIST1 channel", "value")
        if dist.angle_step <= 0 and len(dist.values) > 1:
            raise TelegramError("DIST1 angular step", "must be positive", "value")
        raw = dist.values
        # mm → m; raw 0 is "no echo" whatever the scale says.
        ranges = raw.astype(np.float32) * np.float32(dist.scale / 1000.0)
        if dist.offset != 0.0:
            ranges += np.float32(dist.offset / 1000.0)
        ranges[raw == 0] = 0.0
        intensities: UInt16Array | None = None
        rssi = self.channel("RSSI1")
        if rssi is not None:
            if len(rssi.values) != len(raw):
                raise TelegramError(
                    "RSSI1 count", f"{len(rssi.values)} values, DIST1 has {len(raw)}", "value"
                )
            intensities = rssi.values
        return LaserScan(
            ranges=ranges,
            angle_min=math.radians(dist.start_angle / 10000.0) - math.pi / 2,
            angle_increment=math.radians(dist.angle_step / 10000.0),
            stamp=stamp,
            intensities=intensities,
            scan_counter=self.scan_counter,
            telegram_counter=self.telegram_counter,
            device_status=self.status_word,
            time_increment=self.time_increment,
            scan_period=self.scan_period,
        )


class BodyReader(Protocol):
    """Reads one field at a time; every method raises `TelegramError` naming `field`."""

    def uint(self, field: str, bits: int) -> int: ...
    def sint(self, field: str, bits: int) -> int: ...
    def f32(self, field: str) -> float: ...
    def text(self, field: str, width: int) -> str:
        """A fixed-width name such as the channel content ``DIST1``."""
        ...

    def string(self, field: str) -> str:
        """A length-prefixed string."""
        ...

    def values(self, field: str, count: int, bits: int) -> UInt16Array: ...
    def finish(self, field: str) -> None:
        """Raise unless everything was read."""
        ...


class BodyWriter(Protocol):
    def uint(self, value: int, bits: int) -> None: ...
    def sint(self, value: int, bits: int) -> None: ...
    def f32(self, value: float) -> None: ...
    def text(self, value: str, width: int) -> None: ...
    def string(self, value: str) -> None: ...
    def values(self, values: npt.NDArray[np.integer], bits: int) -> None: ...


# Guards against absurd counts in a mutated telegram (the LMS1xx sends 1 encoder at most, ≤ 5 channels).
MAX_ENCODERS = 8
MAX_CHANNELS = 8


def _flag(r: BodyReader, name: str) -> bool:
    v = r.uint(name, 16)
    if v > 1:
        raise TelegramError(name, f"expected 0 or 1, got {v}", "value")
    return v == 1


def _channel(r: BodyReader, bits: Literal[8, 16], i: int) -> ScanChannel:
    where = f"{bits}-bit channel {i + 1}"
    name = r.text(f"{where} name", 5)
    scale = r.f32(f"{name} scale factor")
    offset = r.f32(f"{name} scale offset")
    if not (math.isfinite(scale) and math.isfinite(offset)):
        raise TelegramError(f"{name} scale factor", "not a finite number", "value")
    start = r.sint(f"{name} start angle", 32)
    step = r.uint(f"{name} angular step", 16)
    count = r.uint(f"{name} count", 16)
    values = r.values(f"{name} values", count, bits)
    return ScanChannel(name, scale, offset, start, step, values, bits)


def decode_scan_body(r: BodyReader, command: str = "sSN") -> ScanTelegram:
    """Decode the fields after ``LMDscandata``, in order, every optional block included."""
    version = r.uint("version", 16)
    device_number = r.uint("device number", 16)
    serial = r.uint("serial number", 32)
    status = (r.uint("device status", 8), r.uint("device status", 8))
    telegram_counter = r.uint("telegram counter", 16)
    scan_counter = r.uint("scan counter", 16)
    generation = r.uint("time since start-up", 32)
    transmission = r.uint("time of transmission", 32)
    inputs = (r.uint("digital inputs", 8), r.uint("digital inputs", 8))
    outputs = (r.uint("digital outputs", 8), r.uint("digital outputs", 8))
    layer = r.sint("layer angle", 16)
    scan_freq = r.uint("scan frequency", 32)
    meas_freq = r.uint("measurement frequency", 32)
    n_enc = r.uint("number of encoders", 16)
    if n_enc > MAX_ENCODERS:
        raise TelegramError("number of encoders", f"{n_enc} is more than any scanner has", "value")
    encoders = tuple(
        Encoder(r.uint("encoder position", 32), r.uint("encoder speed", 16)) for _ in range(n_enc)
    )
    n16 = r.uint("number of 16-bit channels", 16)
    if n16 > MAX_CHANNELS:
        raise TelegramError("number of 16-bit channels", f"{n16} is more than any scanner has", "value")
    ch16 = tuple(_channel(r, 16, i) for i in range(n16))
    n8 = r.uint("number of 8-bit channels", 16)
    if n8 > MAX_CHANNELS:
        raise TelegramError("number of 8-bit channels", f"{n8} is more than any scanner has", "value")
    ch8 = tuple(_channel(r, 8, i) for i in range(n8))
    position = None
    if _flag(r, "position flag"):
        position = SensorPosition(
            r.f32("position x"),
            r.f32("position y"),
            r.f32("position z"),
            r.f32("rotation x"),
            r.f32("rotation y"),
            r.f32("rotation z"),
            r.uint("rotation type", 8),
            r.uint("transmit device name", 8),
        )
    name = r.string("device name") if _flag(r, "device name flag") else None
    comment = r.string("comment") if _flag(r, "comment flag") else None
    time = None
    if _flag(r, "time flag"):
        time = DeviceTime(
            r.uint("time year", 16),
            r.uint("time month", 8),
            r.uint("time day", 8),
            r.uint("time hour", 8),
            r.uint("time minute", 8),
            r.uint("time second", 8),
            r.uint("time microsecond", 32),
        )
    event = None
    if _flag(r, "event flag"):
        event = ScanEvent(
            r.text("event type", 4),
            r.uint("event encoder position", 32),
            r.uint("event time", 32),
            r.sint("event angle", 32),
        )
    r.finish("end of telegram")
    return ScanTelegram(
        version=version,
        device_number=device_number,
        serial_number=serial,
        device_status=status,
        telegram_counter=telegram_counter,
        scan_counter=scan_counter,
        generation_us=generation,
        transmission_us=transmission,
        inputs=inputs,
        outputs=outputs,
        layer_angle=layer,
        scan_frequency=scan_freq,
        measurement_frequency=meas_freq,
        encoders=encoders,
        channels16=ch16,
        channels8=ch8,
        position=position,
        device_name=name,
        comment=comment,
        time=time,
        event=event,
        command=command,
    )


def encode_scan_body(w: BodyWriter, t: ScanTelegram) -> None:
    """The inverse of `decode_scan_body` (the emulator sends what the client parses)."""
    w.uint(t.version, 16)
    w.uint(t.device_number, 16)
    w.uint(t.serial_number, 32)
    w.uint(t.device_status[0], 8)
    w.uint(t.device_status[1], 8)
    w.uint(t.telegram_counter, 16)
    w.uint(t.scan_counter, 16)
    w.uint(t.generation_us, 32)
    w.uint(t.transmission_us, 32)
    w.uint(t.inputs[0], 8)
    w.uint(t.inputs[1], 8)
    w.uint(t.outputs[0], 8)
    w.uint(t.outputs[1], 8)
    w.sint(t.layer_angle, 16)
    w.uint(t.scan_frequency, 32)
    w.uint(t.measurement_frequency, 32)
    w.uint(len(t.encoders), 16)
    for e in t.encoders:
        w.uint(e.position, 32)
        w.uint(e.speed, 16)
    for channels in (t.channels16, t.channels8):
        w.uint(len(channels), 16)
        for ch in channels:
            w.text(ch.name, 5)
            w.f32(ch.scale)
            w.f32(ch.offset)
            w.sint(ch.start_angle, 32)
            w.uint(ch.angle_step, 16)
            w.uint(len(ch.values), 16)
            w.values(ch.values, ch.bits)
    p = t.position
    w.uint(0 if p is None else 1, 16)
    if p is not None:
        for v in (p.x, p.y, p.z, p.rot_x, p.rot_y, p.rot_z):
            w.f32(v)
        w.uint(p.rotation_type, 8)
        w.uint(p.transmit_name, 8)
    for s in (t.device_name, t.comment):
        w.uint(0 if s is None else 1, 16)
        if s is not None:
            w.string(s)
    tm = t.time
    w.uint(0 if tm is None else 1, 16)
    if tm is not None:
        w.uint(tm.year, 16)
        for v in (tm.month, tm.day, tm.hour, tm.minute, tm.second):
            w.uint(v, 8)
        w.uint(tm.microsecond, 32)
    ev = t.event
    w.uint(0 if ev is None else 1, 16)
    if ev is not None:
        w.text(ev.kind, 4)
        w.uint(ev.encoder_position, 32)
        w.uint(ev.time_us, 32)
        w.sint(ev.angle, 32)
