"""CoLa-B, SICK's binary framing, and the LMDscandata telegram in it. Sans-IO.

A frame is ``02 02 02 02`` + payload length (uint32, big-endian) + payload + XOR of the payload bytes.
The payload starts ``<kind> <name> `` in ASCII, then fixed-width big-endian parameters with no
separators; strings are a uint16 length + the characters; an error is ``sFA`` + uint16 code.

glassbot's client speaks CoLa-A; this module lets it read recordings of units driven in CoLa-B
(sick_scan_xd switches them) and lets the emulator play such a unit, so that the client's
dialect-mismatch message can be tested. The scan body is decoded by the same code as CoLa-A
(`glassbot.drivers.sopas.decode_scan_body`), over a `BinaryReader`.
"""

from __future__ import annotations

import struct

import numpy as np
import numpy.typing as npt

from glassbot.drivers.cola_a import Telegram
from glassbot.drivers.sopas import (
    ScanTelegram,
    TelegramError,
    UInt16Array,
    decode_scan_body,
    encode_scan_body,
)
from glassbot.types import LaserScan

MAGIC = b"\x02\x02\x02\x02"
HEADER = 8
MAX_FRAME = 64 * 1024

_U = {8: struct.Struct(">B"), 16: struct.Struct(">H"), 32: struct.Struct(">I")}
_S = {8: struct.Struct(">b"), 16: struct.Struct(">h"), 32: struct.Struct(">i")}
_F32 = struct.Struct(">f")
_LEN = struct.Struct(">I")


def checksum(payload: bytes) -> int:
    """XOR of all payload bytes."""
    if not payload:
        return 0
    return int(np.bitwise_xor.reduce(np.frombuffer(payload, dtype=np.uint8)))


def frame(payload: bytes) -> bytes:
    return MAGIC + _LEN.pack(len(payload)) + payload + bytes((checksum(payload),))


class Framer:
    """Cuts a byte stream into CoLa-B payloads; never raises.

    Resyncs on the next magic after garbage, an impossible length (0 or > `max_frame`) or a bad
    checksum; counts `garbage_bytes` and `bad_checksums`. `cola_a_frames` counts STX-framed ASCII
    telegrams (``02 73``, STX + "s") among the garbage: a peer that speaks CoLa-A.
    """

    def __init__(self, max_frame: int = MAX_FRAME) -> None:
        self._buf = bytearray()
        self._max = max_frame
        self.garbage_bytes = 0
        self.bad_checksums = 0
        self.cola_a_frames = 0  # STX + "s" seen in the garbage: CoLa-A telegrams

    def feed(self, data: bytes) -> list[bytes]:
        buf = self._buf
        buf += data
        out: list[bytes] = []
        while True:
            start = buf.find(MAGIC)
            if start < 0:
                # Keep a possible beginning of the magic; the rest is garbage.
                keep = 0
                while keep < 3 and keep < len(buf) and buf[len(buf) - 1 - keep] == 0x02:
                    keep += 1
                self._drop(len(buf) - keep)
                break
            if start:
                self._drop(start)
            if len(buf) < HEADER:
                break
            (length,) = _LEN.unpack_from(buf, 4)
            if length == 0 or length > self._max:
                self._drop(1)
                continue
            if len(buf) < HEADER + length + 1:
                break
            payload = bytes(buf[HEADER : HEADER + length])
            if checksum(payload) != buf[HEADER + length]:
                self.bad_checksums += 1
                self._drop(1)
                continue
            out.append(payload)
            del buf[: HEADER + length + 1]
        return out

    def _drop(self, n: int) -> None:
        if n <= 0:
            return
        self.cola_a_frames += self._buf.count(b"\x02s", 0, n)
        self.garbage_bytes += n
        del self._buf[:n]


class BinaryReader:
    """Reads big-endian fixed-width fields (a `sopas.BodyReader`)."""

    __slots__ = ("_data", "_pos")

    def __init__(self, data: bytes, pos: int = 0) -> None:
        self._data = data
        self._pos = pos

    def _take(self, field: str, n: int) -> int:
        pos = self._pos
        if pos + n > len(self._data):
            raise TelegramError(field, f"needs {n} bytes, the telegram ends first", "missing")
        self._pos = pos + n
        return pos

    def uint(self, field: str, bits: int) -> int:
        s = _U[bits]
        value: int = s.unpack_from(self._data, self._take(field, s.size))[0]
        return value

    def sint(self, field: str, bits: int) -> int:
        s = _S[bits]
        value: int = s.unpack_from(self._data, self._take(field, s.size))[0]
        return value

    def f32(self, field: str) -> float:
        value: float = _F32.unpack_from(self._data, self._take(field, 4))[0]
        return value

    def text(self, field: str, width: int) -> str:
        pos = self._take(field, width)
        raw = self._data[pos : pos + width]
        if not raw.isalnum():
            raise TelegramError(field, f"expected a {width}-letter name, got {raw!r}")
        return raw.decode("ascii")

    def string(self, field: str) -> str:
        n = self.uint(f"{field} length", 16)
        pos = self._take(field, n)
        return self._data[pos : pos + n].decode("latin-1")

    def values(self, field: str, count: int, bits: int) -> UInt16Array:
        size = count * bits // 8
        pos = self._take(field, size)
        dtype = ">u2" if bits == 16 else "u1"
        return np.frombuffer(self._data, dtype=dtype, count=count, offset=pos).astype(np.uint16)

    def finish(self, field: str) -> None:
        if self._pos != len(self._data):
            rest = len(self._data) - self._pos
            raise TelegramError(field, f"{rest} unexpected bytes after the last field", "trailing")


class BinaryWriter:
    """Collects big-endian fields (a `sopas.BodyWriter`)."""

    __slots__ = ("_parts",)

    def __init__(self) -> None:
        self._parts: list[bytes] = []

    def raw(self, data: bytes) -> None:
        self._parts.append(data)

    def uint(self, value: int, bits: int) -> None:
        self._parts.append(_U[bits].pack(value))

    def sint(self, value: int, bits: int) -> None:
        self._parts.append(_S[bits].pack(value))

    def f32(self, value: float) -> None:
        self._parts.append(_F32.pack(value))

    def text(self, value: str, width: int) -> None:
        raw = value.encode("ascii")
        if len(raw) != width:
            raise ValueError(f"{value!r} is not {width} characters")
        self._parts.append(raw)

    def string(self, value: str) -> None:
        raw = value.encode("latin-1")
        self._parts.append(_U[16].pack(len(raw)) + raw)

    def values(self, values: npt.NDArray[np.integer], bits: int) -> None:
        dtype = ">u2" if bits == 16 else "u1"
        if len(values) and (int(values.min()) < 0 or int(values.max()) >> bits):
            raise ValueError(f"values do not fit in {bits} bits")
        self._parts.append(np.asarray(values).astype(dtype).tobytes())

    def payload(self) -> bytes:
        return b"".join(self._parts)


_KINDS = frozenset(
    {b"sRN", b"sWN", b"sMN", b"sEN", b"sRA", b"sWA", b"sAN", b"sEA", b"sSN", b"sMA", b"sFA", b"sRI"}
)


def parse_telegram(payload: bytes) -> Telegram:
    """Kind, name and the raw binary arguments; for ``sFA`` the args are the uint16 code."""
    kind = payload[:3]
    if kind not in _KINDS:
        raise TelegramError("command type", f"expected sXX (sRA, sAN, sFA…), got {payload[:8]!r}")
    if kind == b"sFA":
        return Telegram("sFA", "", payload[3:])
    if len(payload) < 5 or payload[3] != 0x20:
        raise TelegramError("command name", "missing")
    rest = payload[4:]
    cut = rest.find(b" ")
    name, args = (rest, b"") if cut < 0 else (rest[:cut], rest[cut + 1 :])
    if not name or not all(0x21 <= c <= 0x7E for c in name):
        raise TelegramError("command name", f"expected a printable name, got {name[:24]!r}")
    return Telegram(kind.decode("ascii"), name.decode("ascii"), args)


def parse_sfa(args: bytes) -> int:
    r = BinaryReader(args)
    code = r.uint("sFA code", 16)
    r.finish("sFA code")
    return code


def encode_command(kind: str, name: str, args: bytes = b"") -> bytes:
    """``kind name `` + binary args (``sFA`` takes no name: ``encode_command("sFA", "", code)``)."""
    if kind == "sFA":
        return b"sFA" + args
    head = f"{kind} {name}".encode("ascii")
    return head + b" " + args if args else head


_SCAN_PREFIXES = {b"sSN LMDscandata ": "sSN", b"sRA LMDscandata ": "sRA"}


def parse_scan_telegram(payload: bytes) -> ScanTelegram:
    """Every field of a binary ``sSN``/``sRA LMDscandata`` payload (frame header and checksum removed)."""
    command = _SCAN_PREFIXES.get(payload[:16])
    if command is None:
        raise TelegramError("command", f"not an LMDscandata telegram: {payload[:20]!r}")
    return decode_scan_body(BinaryReader(payload, 16), command)


def parse_scan(payload: bytes, stamp: float = 0.0) -> LaserScan:
    return parse_scan_telegram(payload).to_laser_scan(stamp)


def encode_scan(telegram: ScanTelegram) -> bytes:
    w = BinaryWriter()
    w.raw(f"{telegram.command} LMDscandata ".encode("ascii"))
    encode_scan_body(w, telegram)
    return w.payload()
