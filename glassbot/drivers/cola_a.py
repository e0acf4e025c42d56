"""CoLa-A, SICK's ASCII framing, and the LMDscandata scan telegram in it. Sans-IO: bytes in, values out.

A telegram is ``STX`` (0x02) + printable ASCII payload + ``ETX`` (0x03); no length, no checksum.
Tokens are separated by one space. The device writes unsigned numbers as uppercase hex without
leading zeros, signed ones (angles) as 32-bit two's complement hex, floats as the 8 hex digits of
their IEEE-754 bits and strings as ``<hex length> <chars>`` (which may contain spaces); a host may
also write numbers in decimal with an explicit sign (``+5000``, ``-450000``).

- `frame` / `Framer`: payload ↔ bytes on the wire; the framer keeps a bounded buffer, drops garbage
  before STX, resyncs on a frame cut short, and notes when the peer speaks CoLa-B (binary).
- token functions (`hex_token`, `dec_token`, `int32_token`, `float_token`, `string_token` and the
  `decode_*` counterparts) and `AsciiReader`/`AsciiWriter` for whole parameter lists.
- `parse_telegram`: any telegram → `Telegram(kind, name, args)`; `parse_sfa` reads an error code.
- `parse_scan(payload, stamp=0.0) -> LaserScan` and `parse_scan_telegram(payload) -> ScanTelegram`
  (everything the telegram says, including the device clock, which `Lms100` maps to host time);
  `encode_scan` is the inverse, used by the emulator.

Every error is a `TelegramError` (a `glassbot.errors.ProtocolError`, a `ValueError`) naming the field;
`ColaError` is the device's own ``sFA``. The body layout is shared with CoLa-B (`glassbot.drivers.sopas`).
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from glassbot.drivers.sopas import (
    REPLY_KIND,
    SOPAS_ERRORS,
    ColaError,
    DialectError,
    ScanChannel,
    ScanTelegram,
    TelegramError,
    UInt16Array,
    decode_scan_body,
    encode_scan_body,
)
from glassbot.types import LaserScan

__all__ = [
    "MAX_FRAME",
    "REPLY_KIND",
    "SOPAS_ERRORS",
    "AsciiReader",
    "AsciiWriter",
    "ColaError",
    "DialectError",
    "Framer",
    "ScanChannel",
    "ScanTelegram",
    "Telegram",
    "TelegramError",
    "angle_token",
    "dec_token",
    "decode_float",
    "decode_int",
    "decode_uint",
    "encode_command",
    "encode_scan",
    "float_token",
    "frame",
    "hex_token",
    "int32_token",
    "parse_scan",
    "parse_scan_telegram",
    "parse_sfa",
    "parse_telegram",
    "string_token",
]

STX = 0x02
ETX = 0x03
COLA_B_MAGIC = b"\x02\x02\x02\x02"
# A 1081-beam DIST1+RSSI1 telegram is ~11 kB, all four channels ~22 kB; anything longer is broken.
MAX_FRAME = 64 * 1024


def frame(payload: bytes) -> bytes:
    """``STX payload ETX``. The payload must not contain STX or ETX (CoLa-A payloads are printable)."""
    if STX in payload or ETX in payload:
        raise TelegramError("payload", "contains STX or ETX, which CoLa-A cannot carry")
    return b"\x02" + payload + b"\x03"


class Framer:
    """Cuts a byte stream into CoLa-A payloads; never raises.

    Bytes before an STX are garbage (counted in `garbage_bytes`). A frame with a second STX before
    its ETX was cut short: it is dropped and the framer resyncs at the new STX. A frame longer than
    `max_frame` is dropped whole (`discarded_frames`), as soon as it is that long without an ETX: the
    buffer stays bounded, and what comes out does not depend on how the stream was split into reads.
    `cola_b_seen` turns true when the stream carries the CoLa-B start sequence ``02 02 02 02``, i.e.
    the peer speaks the binary dialect. `feed` is linear in the bytes fed, whatever they are.
    """

    def __init__(self, max_frame: int = MAX_FRAME) -> None:
        self._buf = bytearray()
        self._checked = 1  # buf[1:_checked] is known to hold no STX and no ETX
        self._recent = b""  # the last bytes fed, to see the CoLa-B magic across reads
        self._max = max_frame
        self.garbage_bytes = 0
        self.discarded_frames = 0
        self.cola_b_seen = False

    @property
    def buffered(self) -> int:
        return len(self._buf)

    def feed(self, data: bytes) -> list[bytes]:
        """The complete payloads in the stream so far. Linear in the bytes fed, whatever they are:
        a run of cut-short frames (junk full of STX) is dropped in one step, from the first STX to
        the last one before the next ETX, and the buffer is compacted once per feed."""
        buf = self._buf
        if not self.cola_b_seen:
            window = self._recent + data
            self.cola_b_seen = COLA_B_MAGIC in window
            self._recent = window[-3:]
        buf += data
        out: list[bytes] = []
        n = len(buf)
        pos = 0  # where the frame being read starts (an STX), once the garbage before it is skipped
        checked = self._checked  # buf[pos + 1:checked] holds no STX and no ETX
        while pos < n:
            if buf[pos] != STX:
                start = buf.find(STX, pos)
                if start < 0:
                    self.garbage_bytes += n - pos
                    pos = n
                    break
                self.garbage_bytes += start - pos
                pos, checked = start, start + 1
            end = buf.find(ETX, checked)
            # An STX before the ETX cut the frame short, and so on: the frame that may be whole
            # starts at the last STX before the ETX (or before the end of the buffer).
            last = buf.rfind(STX, checked, end if end >= 0 else n)
            if last > pos:
                self.discarded_frames += buf.count(STX, pos, last)
                self.garbage_bytes += last - pos
                pos = last
            if end < 0:
                if n - pos > self._max:
                    self.discarded_frames += 1
                    self.garbage_bytes += n - pos
                    pos = n
                checked = n
                break
            if end - pos > self._max:  # as long as one dropped above before its ETX came
                self.discarded_frames += 1
                self.garbage_bytes += end + 1 - pos
            else:
                out.append(bytes(buf[pos + 1 : end]))
            pos, checked = end + 1, end + 2
        del buf[:pos]
        self._checked = max(1, checked - pos)
        return out


# ---------------------------------------------------------------------------------------------------
# Tokens

_HEX = re.compile(rb"[0-9A-Fa-f]{1,8}")
_DEC = re.compile(rb"[+-][0-9]{1,11}")
_LONG_HEX = re.compile(rb"[0-9A-Fa-f]{9,}")


def hex_token(value: int) -> bytes:
    """An unsigned number as the device writes it: uppercase hex, no leading zeros."""
    if value < 0:
        raise ValueError(f"hex_token needs an unsigned value, got {value}")
    return b"%X" % value


def dec_token(value: int) -> bytes:
    """A number in decimal with an explicit sign, as a host may send it: ``+5000``, ``-450000``."""
    return b"%+d" % value


def int32_token(value: int) -> bytes:
    """A signed 32-bit number (an angle) as 32-bit two's complement hex: −450000 → ``FFF92230``."""
    if not -(2**31) <= value < 2**31:
        raise ValueError(f"{value} does not fit in 32 bits")
    return b"%X" % (value & 0xFFFFFFFF)


def float_token(value: float) -> bytes:
    """A float32 as the 8 hex digits of its IEEE-754 bits: 1.0 → ``3F800000``."""
    return b"%08X" % struct.unpack(">I", struct.pack(">f", value))[0]


def string_token(value: str | bytes) -> bytes:
    """``<hex length> <chars>``; the characters may contain spaces."""
    raw = value.encode("latin-1") if isinstance(value, str) else value
    return b"%X %s" % (len(raw), raw) if raw else b"0"


def _show(tok: bytes) -> str:
    return repr(tok[:24]) + ("…" if len(tok) > 24 else "")


def decode_uint(tok: bytes, field: str, bits: int = 32) -> int:
    """Hex (device style) or signed decimal (host style) → an unsigned int of `bits` bits."""
    if _HEX.fullmatch(tok):
        v = int(tok, 16)
    elif _DEC.fullmatch(tok):
        v = int(tok)
        if v < 0:
            raise TelegramError(field, f"negative value {v} for an unsigned field", "overflow")
    elif _LONG_HEX.fullmatch(tok):
        raise TelegramError(field, f"{_show(tok)} has more than 8 hex digits", "overflow")
    else:
        raise TelegramError(field, f"expected a hex or signed decimal number, got {_show(tok)}")
    if v >> bits:
        raise TelegramError(field, f"{v} does not fit in {bits} bits", "overflow")
    return v


def decode_int(tok: bytes, field: str, bits: int = 32) -> int:
    """Two's complement hex of `bits` bits, or signed decimal → a signed int."""
    if _HEX.fullmatch(tok):
        if len(tok) * 4 > bits:
            raise TelegramError(field, f"{_show(tok)} has more than {bits // 4} hex digits", "overflow")
        v = int(tok, 16)
        return v - (1 << bits) if v >> (bits - 1) else v
    if _DEC.fullmatch(tok):
        v = int(tok)
        if not -(1 << (bits - 1)) <= v < (1 << (bits - 1)):
            raise TelegramError(field, f"{v} does not fit in a signed {bits}-bit field", "overflow")
        return v
    raise TelegramError(field, f"expected a hex or signed decimal number, got {_show(tok)}")


def decode_float(tok: bytes, field: str) -> float:
    """8 hex digits of IEEE-754 bits → float."""
    if not _HEX.fullmatch(tok):
        raise TelegramError(field, f"expected the 8 hex digits of a float, got {_show(tok)}")
    value: float = struct.unpack(">f", int(tok, 16).to_bytes(4, "big"))[0]
    return value


# Hex digit value of each byte; 16 for the space separator; 255 for anything else.
_DIGIT = np.full(256, 255, dtype=np.uint8)
for _i, _c in enumerate(b"0123456789ABCDEF"):
    _DIGIT[_c] = _i
for _i, _c in enumerate(b"abcdef"):
    _DIGIT[_c] = 10 + _i
_DIGIT[0x20] = 16


class AsciiReader:
    """Reads CoLa-A fields from `data` starting at byte `pos` (a `sopas.BodyReader`)."""

    __slots__ = ("_data", "_digits", "_n", "_pos", "_spaces")

    def __init__(self, data: bytes, pos: int = 0) -> None:
        self._data = data
        self._n = len(data)
        self._pos = pos
        self._digits: npt.NDArray[np.uint8] | None = None
        self._spaces: npt.NDArray[np.intp] | None = None

    @property
    def at_end(self) -> bool:
        return self._pos >= self._n

    def token(self, field: str) -> bytes:
        pos = self._pos
        if pos >= self._n:
            raise TelegramError(field, "the telegram ends before this field", "missing")
        end = self._data.find(b" ", pos)
        if end < 0:
            end = self._n
        if end == pos:
            raise TelegramError(field, "empty field (two spaces in a row)")
        self._pos = end + 1
        return self._data[pos:end]

    def uint(self, field: str, bits: int) -> int:
        return decode_uint(self.token(field), field, bits)

    def sint(self, field: str, bits: int) -> int:
        return decode_int(self.token(field), field, bits)

    def f32(self, field: str) -> float:
        return decode_float(self.token(field), field)

    def text(self, field: str, width: int) -> str:
        tok = self.token(field)
        if len(tok) > width or not tok.isalnum():
            raise TelegramError(field, f"expected a name of up to {width} letters, got {_show(tok)}")
        return tok.decode("ascii")

    def string(self, field: str) -> str:
        n = self.uint(f"{field} length", 16)
        if n == 0:
            return ""
        pos = self._pos
        if pos + n > self._n:
            raise TelegramError(field, f"announces {n} characters, the telegram has fewer", "missing")
        value = self._data[pos : pos + n]
        pos += n
        if pos < self._n:
            if self._data[pos] != 0x20:
                raise TelegramError(field, f"longer than its announced length {n}")
            pos += 1
        self._pos = pos
        return value.decode("latin-1")

    def values(self, field: str, count: int, bits: int) -> UInt16Array:
        """`count` hex tokens, decoded at once (vectorised: this is the parser's hot path)."""
        if count == 0:
            return np.zeros(0, dtype=np.uint16)
        pos = self._pos
        if pos >= self._n:
            raise TelegramError(field, f"{count} values announced, none present", "missing")
        if self._digits is None or self._spaces is None:
            raw = np.frombuffer(self._data, dtype=np.uint8)
            self._digits = _DIGIT[raw]
            self._spaces = np.flatnonzero(raw == 0x20)
        digits, spaces = self._digits, self._spaces
        first = int(np.searchsorted(spaces, pos))
        last = first + count - 1  # the space after the last value (or the end of the telegram)
        if last < len(spaces):
            end = int(spaces[last])
        elif last == len(spaces):
            end = self._n
        else:
            raise TelegramError(field, f"{count} values announced, fewer present", "missing")
        inner = spaces[first:last]
        starts = np.empty(count, dtype=np.intp)
        starts[0] = pos
        starts[1:] = inner + 1
        ends = np.empty(count, dtype=np.intp)
        ends[:-1] = inner
        ends[-1] = end
        lengths = ends - starts
        shortest, longest = int(lengths.min()), int(lengths.max())
        if shortest < 1:
            raise TelegramError(field, "empty value (two spaces in a row)")
        if longest > 8:
            raise TelegramError(field, "a value has more than 8 hex digits", "overflow")
        if int(digits[pos:end].max()) > 16:
            raise TelegramError(field, "a value holds a character that is not a hex digit")
        # Right-align every token in `longest` columns, then Horner over the columns.
        acc = np.zeros(count, dtype=np.uint32)
        for col in range(longest):
            idx = ends - (longest - col)
            d = digits[np.maximum(idx, 0)].astype(np.uint32)
            d[idx < starts] = 0
            acc = acc * 16 + d
        if int(acc.max()) >> bits:
            raise TelegramError(field, f"a value does not fit in {bits} bits", "overflow")
        self._pos = end + 1
        return acc.astype(np.uint16)

    def finish(self, field: str) -> None:
        if self._pos < self._n:
            rest = self._data[self._pos :]
            raise TelegramError(field, f"unexpected data after the last field: {_show(rest)}", "trailing")


_HEX_TABLE: list[bytes] = []


def _hex_table() -> list[bytes]:
    # The emulator encodes ~50k values a second; a look-up is 4x faster than formatting each one.
    if not _HEX_TABLE:
        _HEX_TABLE.extend(b"%X" % i for i in range(65536))
    return _HEX_TABLE


class AsciiWriter:
    """Collects CoLa-A tokens (a `sopas.BodyWriter`); `payload()` joins them."""

    __slots__ = ("_parts",)

    def __init__(self) -> None:
        self._parts: list[bytes] = []

    def token(self, tok: bytes) -> None:
        self._parts.append(tok)

    def uint(self, value: int, bits: int) -> None:
        if value < 0 or value >> bits:
            raise ValueError(f"{value} does not fit in an unsigned {bits}-bit field")
        self._parts.append(b"%X" % value)

    def sint(self, value: int, bits: int) -> None:
        if not -(1 << (bits - 1)) <= value < (1 << (bits - 1)):
            raise ValueError(f"{value} does not fit in a signed {bits}-bit field")
        self._parts.append(b"%X" % (value & ((1 << bits) - 1)))

    def f32(self, value: float) -> None:
        self._parts.append(float_token(value))

    def text(self, value: str, width: int) -> None:
        if not value or len(value) > width or " " in value:
            raise ValueError(f"{value!r} is not a name of up to {width} characters")
        self._parts.append(value.encode("ascii"))

    def string(self, value: str) -> None:
        self._parts.append(string_token(value))

    def values(self, values: npt.NDArray[np.integer], bits: int) -> None:
        if len(values) == 0:
            return
        if int(values.min()) < 0 or int(values.max()) >> bits:
            raise ValueError(f"values do not fit in {bits} bits")
        table = _hex_table()
        self._parts.append(b" ".join([table[v] for v in values.tolist()]))

    def payload(self) -> bytes:
        return b" ".join(self._parts)


# ---------------------------------------------------------------------------------------------------
# Telegrams

_KIND = re.compile(rb"s[A-Z]{2}")
_NAME = re.compile(rb"[!-~]{1,64}")


@dataclass(frozen=True, slots=True)
class Telegram:
    """``<kind> <name> <args>``; for ``sFA`` the name is empty and `args` holds the error code."""

    kind: str
    name: str
    args: bytes = b""

    def reader(self) -> AsciiReader:
        return AsciiReader(self.args)

    def __str__(self) -> str:
        return f"{self.kind} {self.name}".rstrip()


def encode_command(kind: str, name: str, *params: bytes) -> bytes:
    """The payload ``kind name param…`` (params are tokens, e.g. from `hex_token`)."""
    return b" ".join((kind.encode("ascii"), name.encode("ascii"), *params))


def parse_telegram(payload: bytes) -> Telegram:
    """Split any CoLa-A payload into kind, name and the raw argument bytes."""
    kind = payload[:3]
    if not _KIND.fullmatch(kind):
        raise TelegramError("command type", f"expected sXX (sRA, sAN, sFA…), got {_show(payload[:8])}")
    if len(payload) > 3 and payload[3] != 0x20:
        raise TelegramError("command type", f"no space after {kind.decode()}")
    if kind == b"sFA":
        return Telegram("sFA", "", payload[4:])
    rest = payload[4:]
    cut = rest.find(b" ")
    name, args = (rest, b"") if cut < 0 else (rest[:cut], rest[cut + 1 :])
    if not _NAME.fullmatch(name):
        raise TelegramError("command name", f"expected a printable name, got {_show(name)}")
    return Telegram(kind.decode("ascii"), name.decode("ascii"), args)


def parse_sfa(args: bytes) -> int:
    """The code of an ``sFA <hex>`` telegram."""
    r = AsciiReader(args)
    code = r.uint("sFA code", 16)
    r.finish("sFA code")
    return code


# ---------------------------------------------------------------------------------------------------
# Scans

_SCAN_PREFIXES = {b"sSN LMDscandata ": "sSN", b"sRA LMDscandata ": "sRA"}
_PREFIX_LEN = 16


def parse_scan_telegram(payload: bytes) -> ScanTelegram:
    """Every field of an ``sSN``/``sRA LMDscandata`` payload (STX/ETX removed)."""
    command = _SCAN_PREFIXES.get(payload[:_PREFIX_LEN])
    if command is None:
        raise TelegramError("command", f"not an LMDscandata telegram: {_show(payload[:20])}")
    return decode_scan_body(AsciiReader(payload, _PREFIX_LEN), command)


def parse_scan(payload: bytes, stamp: float = 0.0) -> LaserScan:
    """An ``LMDscandata`` payload as a `LaserScan` in the robot frame (see `ScanTelegram.to_laser_scan`).

    The angular step is the telegram's own. The codec cannot know host time: pass `stamp`, or use
    `parse_scan_telegram` and map ``generation_us`` yourself as `Lms100` does.
    """
    return parse_scan_telegram(payload).to_laser_scan(stamp)


def encode_scan(telegram: ScanTelegram) -> bytes:
    """The CoLa-A payload of a scan telegram (without STX/ETX)."""
    w = AsciiWriter()
    w.token(telegram.command.encode("ascii"))
    w.token(b"LMDscandata")
    encode_scan_body(w, telegram)
    return w.payload()


def angle_token(degrees: float) -> bytes:
    """An angle in degrees as the 1/10000° two's complement hex the device uses."""
    return int32_token(round(degrees * 10000))
