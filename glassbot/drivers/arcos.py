"""ARCOS, the Pioneer P3-DX's client–server protocol: packets, commands, SIPs, odometry. No I/O.

One codec for both ends of the link: the driver (`aria_p3dx`) encodes commands and parses server
packets; the emulator (`glassbot.sim.p3dx_emulator`) parses commands and encodes server packets with
the same functions, so there is one truth per protocol. The reference, with the byte-level examples
the tests check, is `docs/protocols/arcos_p3dx.md`.

A packet on the wire is ``FA FB N body… CHK_HI CHK_LO``: N counts the body and the two checksum
bytes; the body is the command number (client→server) or the packet type (server→client) followed
by its argument or payload. Integers are little-endian; the checksum is the only big-endian field.
Client integer arguments are sign and magnitude (0x3B positive, 0x1B negative), never two's
complement; string arguments are 0x2B, a length byte and the raw bytes.

Everything here raises `ArcosError` (a `glassbot.errors.ProtocolError`) for bytes that break the
protocol, except `Framer.feed`, which never raises: it drops and counts what it cannot use.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import Any, Final

from glassbot.errors import ProtocolError
from glassbot.types import Pose2D, wrap_angle

HEADER: Final = b"\xfa\xfb"
MIN_COUNT: Final = 3  # a bare command: command byte + 2 checksum bytes
MAX_COUNT: Final = 249  # the AROS manual's limit
MAX_PACKET: Final = MAX_COUNT + 3
MAX_STRING: Final = 199  # ARIA refuses longer string arguments

ARG_INT: Final = 0x3B
ARG_NEG_INT: Final = 0x1B
ARG_STRING: Final = 0x2B

# 4096 heading units per turn.
ANGLE_UNIT_RAD: Final = 2.0 * math.pi / 4096.0


class ArcosError(ProtocolError):
    """Bytes or values that do not follow ARCOS."""


class Command(IntEnum):
    """Client command numbers ([A] ArCommands.h). SYNC0/1/2 share 0/1/2 with PULSE/OPEN/CLOSE."""

    PULSE = 0
    OPEN = 1
    CLOSE = 2
    POLLING = 3
    ENABLE = 4
    SETA = 5
    SETV = 6
    SETO = 7
    MOVE = 8
    ROTATE = 9
    SETRV = 10
    VEL = 11
    HEAD = 12
    DHEAD = 13
    SAY = 15
    JOYINFO = 17
    CONFIG = 18
    ENCODER = 19
    SETRVDIR = 20
    RVEL = 21
    DCHEAD = 22
    SETRA = 23
    SONAR = 28
    STOP = 29
    DIGOUT = 30
    VEL2 = 32
    IOREQUEST = 40
    BUMPSTALL = 44
    SONARCYCLE = 48
    HOSTBAUD = 50
    E_STOP = 55
    E_STALL = 56
    GYRO = 58
    BATTERYINFO = 62
    SOUNDTOG = 92
    BATTEST = 250
    RESET = 253
    MAINTENANCE = 255


SYNC0: Final = 0
SYNC1: Final = 1
SYNC2: Final = 2


class PacketType(IntEnum):
    """Server packet types."""

    SYNC0 = 0x00
    SYNC1 = 0x01
    SYNC2 = 0x02
    CONFIG = 0x20
    SIP_STOPPED = 0x32
    SIP_MOVING = 0x33
    ENCODER = 0x90
    IO = 0xF0
    RESET_FE = 0xFE
    RESET_FF = 0xFF


SIP_TYPES: Final = frozenset({PacketType.SIP_STOPPED, PacketType.SIP_MOVING})

# HOSTBAUD codes ↔ rates.
BAUD_CODES: Final[dict[int, int]] = {0: 9600, 1: 19200, 2: 38400, 3: 57600, 4: 115200}
BAUD_TO_CODE: Final[dict[int, int]] = {rate: code for code, rate in BAUD_CODES.items()}


# --------------------------------------------------------------------------------------------- framing


def checksum(body: bytes | bytearray | memoryview) -> int:
    """The ARCOS checksum of a packet body (command/type byte to the end of the arguments).

    The sum of the big-endian 16-bit words, modulo 2**16; an odd last byte is XORed into the low byte.
    """
    n = len(body)
    pairs = n // 2
    c = sum(struct.unpack_from(f">{pairs}H", body)) & 0xFFFF if pairs else 0
    if n & 1:
        c ^= body[n - 1]
    return c


def frame(body: bytes | bytearray) -> bytes:
    """A complete wire packet around `body` (type or command byte plus arguments)."""
    count = len(body) + 2
    if not MIN_COUNT <= count <= MAX_COUNT:
        raise ArcosError(f"packet body of {len(body)} bytes: the count must be {MIN_COUNT}..{MAX_COUNT}")
    return HEADER + bytes((count,)) + bytes(body) + checksum(body).to_bytes(2, "big")


def _check_number(command: int) -> None:
    if not 0 <= command <= 0xFF:
        raise ArcosError(f"command number {command} does not fit in a byte")


def encode(command: int, arg: int | str | bytes | None = None) -> bytes:
    """A client command packet.

    `arg` None: the bare command. An int ≥ 0: 0x3B and uint16 LE. A negative int: 0x1B and the
    magnitude as uint16 LE (sign and magnitude). str/bytes: 0x2B, a length byte, the raw bytes.
    """
    _check_number(command)
    if arg is None:
        return frame(bytes((command,)))
    if isinstance(arg, int):  # bool included: ENABLE True is ENABLE 1
        magnitude = abs(int(arg))
        if magnitude > 0xFFFF:
            raise ArcosError(f"argument {arg} of command {command}: the magnitude must fit in 16 bits")
        kind = ARG_INT if arg >= 0 else ARG_NEG_INT
        return frame(bytes((command, kind)) + magnitude.to_bytes(2, "little"))
    data = arg.encode("ascii") if isinstance(arg, str) else bytes(arg)
    if len(data) > MAX_STRING:
        raise ArcosError(f"string argument of command {command} is {len(data)} bytes, at most {MAX_STRING}")
    return frame(bytes((command, ARG_STRING, len(data))) + data)


def vel2_arg(left: int, right: int) -> int:
    """VEL2's argument: an int16 with the left wheel in the high byte and the right in the low byte.

    Each wheel is a signed byte in units of Vel2Divisor (20 mm/s). The whole word then goes through
    the sign-and-magnitude rule, as ARIA sends it.
    """
    for name, value in (("left", left), ("right", right)):
        if not -128 <= value <= 127:
            raise ArcosError(f"VEL2 {name} wheel {value} does not fit in a signed byte")
    word = ((left & 0xFF) << 8) | (right & 0xFF)
    return word - 0x10000 if word & 0x8000 else word


def vel2_split(arg: int) -> tuple[int, int]:
    """The (left, right) signed wheel bytes of a decoded VEL2 argument."""
    word = arg & 0xFFFF
    left, right = word >> 8, word & 0xFF
    return (left - 256 if left & 0x80 else left), (right - 256 if right & 0x80 else right)


class Framer:
    """Bytes in, complete valid packets out (each the whole wire packet, from FA FB to the checksum).

    Resynchronises on FA FB, rejects counts outside 3..249 and bad checksums. After a rejection it
    skips only the first header byte and scans on, so a real packet that a false header swallowed is
    still found. `feed` never raises; what it drops it counts. The buffer never holds more than one
    maximal packet between calls.
    """

    __slots__ = ("_buf", "bad_checksum", "bad_count", "expired", "garbage_bytes", "packets")

    def __init__(self) -> None:
        self._buf = bytearray()
        self.packets = 0  # valid packets delivered
        self.bad_checksum = 0  # candidates whose checksum did not match
        self.bad_count = 0  # headers followed by a count outside 3..249
        self.expired = 0  # partial packets given up by `expire()`
        self.garbage_bytes = 0  # bytes skipped while looking for a header

    @property
    def dropped(self) -> int:
        """Rejected packet candidates of every kind."""
        return self.bad_checksum + self.bad_count + self.expired

    @property
    def partial(self) -> bool:
        """Bytes are buffered that do not yet make a packet."""
        return bool(self._buf)

    @property
    def buffered(self) -> int:
        """How many bytes are buffered that do not yet make a packet."""
        return len(self._buf)

    def feed(self, data: bytes | bytearray | memoryview) -> list[bytes]:
        if data:
            self._buf += data
        return self._scan()

    def expire(self) -> list[bytes]:
        """Give up the partial packet at the head (the link stalled inside it) and scan on."""
        if not self._buf:
            return []
        if self._buf.startswith(HEADER):
            self.expired += 1
            del self._buf[:1]
        else:  # a lone trailing FA that never became a header
            self.garbage_bytes += len(self._buf)
            self._buf.clear()
        return self._scan()

    def reset(self) -> None:
        """Forget buffered bytes (after a baud change, say)."""
        self._buf.clear()

    def _scan(self) -> list[bytes]:
        buf = self._buf
        out: list[bytes] = []
        pos = 0
        end = len(buf)
        while True:
            start = buf.find(HEADER, pos)
            if start < 0:
                # Keep a trailing FA: it may be the first half of the next header.
                keep = end - 1 if end > pos and buf[end - 1] == 0xFA else end
                self.garbage_bytes += keep - pos
                pos = keep
                break
            self.garbage_bytes += start - pos
            pos = start
            if end - pos < 3:
                break
            count = buf[pos + 2]
            if count < MIN_COUNT or count > MAX_COUNT:
                self.bad_count += 1
                pos += 1
                continue
            total = count + 3
            if end - pos < total:
                break
            body = memoryview(buf)[pos + 3 : pos + total - 2]
            want = (buf[pos + total - 2] << 8) | buf[pos + total - 1]
            ok = checksum(body) == want
            body.release()
            if not ok:
                self.bad_checksum += 1
                pos += 1
                continue
            out.append(bytes(buf[pos : pos + total]))
            self.packets += 1
            pos += total
        if pos:
            del buf[:pos]
        return out


def _payload(packet: bytes, what: str) -> memoryview:
    """The body of a full wire packet (type byte first), after checking its frame."""
    if len(packet) < MIN_COUNT + 3 or packet[:2] != HEADER:
        raise ArcosError(f"{what}: not an ARCOS packet ({packet[:8].hex(' ')}…)")
    count = packet[2]
    if count + 3 != len(packet):
        raise ArcosError(f"{what}: count byte says {count + 3} bytes, the packet has {len(packet)}")
    body = memoryview(packet)[3:-2]
    if checksum(body) != int.from_bytes(packet[-2:], "big"):
        raise ArcosError(f"{what}: bad checksum")
    return body


# ------------------------------------------------------------------------------ client commands, decoded


@dataclass(frozen=True, slots=True)
class CommandPacket:
    """A client command as the robot reads it: the number and its decoded argument."""

    command: int
    arg: int | bytes | None = None


def parse_command(packet: bytes) -> CommandPacket:
    """Decode a client command packet (the emulator's side of `encode`)."""
    body = bytes(_payload(packet, "command"))
    command = body[0]
    rest = body[1:]
    if not rest:
        return CommandPacket(command)
    kind = rest[0]
    if kind in (ARG_INT, ARG_NEG_INT):
        if len(rest) == 1:
            return CommandPacket(command)  # p2os sends SETO as `07 3B` with no value
        if len(rest) != 3:
            raise ArcosError(f"command {command}: an int argument takes 2 bytes, got {len(rest) - 1}")
        magnitude = int.from_bytes(rest[1:3], "little")
        return CommandPacket(command, magnitude if kind == ARG_INT else -magnitude)
    if kind == ARG_STRING:
        if len(rest) < 2 or rest[1] != len(rest) - 2:
            raise ArcosError(f"command {command}: the string's length byte does not match its data")
        return CommandPacket(command, rest[2:])
    raise ArcosError(f"command {command}: unknown argument type 0x{kind:02X}")


# ------------------------------------------------------------------------------------------------ SIP


def _s16(v: int) -> int:
    return v - 0x10000 if v & 0x8000 else v


@dataclass(frozen=True, slots=True)
class Sip:
    """A standard server information packet, in the robot's raw units.

    Positions are in DistConvFactor units, the heading in 4096ths of a turn, wheel speeds in mm/s
    (× VelConvFactor), sonar ranges in mm (× RangeConvFactor). Trailing fields that the firmware did
    not send are None.
    """

    moving: bool  # type 0x33; MobileSim always sends 0x32, so judge motion by the speeds
    xpos: int  # uint16 as sent; the low 15 bits count
    ypos: int
    thpos: int  # int16
    left_vel: int  # mm/s
    right_vel: int
    battery: int  # 0.1 V
    stall_bumpers: int  # bit 0 left stall, 1–7 rear bumpers, 8 right stall, 9–15 front bumpers
    control: int  # heading setpoint, heading units
    flags: int
    compass: int  # 2° units
    sonars: tuple[tuple[int, int], ...] = ()  # (disc number, range)
    grip_state: int | None = None
    anport: int | None = None
    analog: int | None = None
    digin: int | None = None
    digout: int | None = None
    battery_x10: int | None = None
    charge_state: int | None = None
    rotvel: int | None = None  # 0.1 deg/s
    fault_flags: int | None = None
    latvel: int | None = None
    temperature: int | None = None  # °C, −127 = none
    state_of_charge: int | None = None  # %
    uc_time: int | None = None  # µs
    flags3: int | None = None

    @property
    def motors_enabled(self) -> bool:
        return bool(self.flags & 0x0001)

    @property
    def estop_pressed(self) -> bool:
        return bool(self.flags & 0x0020)

    @property
    def left_stall(self) -> bool:
        return bool(self.stall_bumpers & 0x0001)

    @property
    def right_stall(self) -> bool:
        return bool(self.stall_bumpers & 0x0100)

    @property
    def stalled(self) -> bool:
        return self.left_stall or self.right_stall

    def front_bumpers(self, n: int = 7) -> tuple[bool, ...]:
        """The first `n` front bumper segments (bits 9…), in the firmware's order."""
        return tuple(bool(self.stall_bumpers & (1 << (9 + i))) for i in range(min(n, 7)))

    def rear_bumpers(self, n: int = 7) -> tuple[bool, ...]:
        """The first `n` rear bumper segments (bits 1…)."""
        return tuple(bool(self.stall_bumpers & (1 << (1 + i))) for i in range(min(n, 7)))

    @property
    def battery_volts(self) -> float:
        return (self.battery_x10 if self.battery_x10 is not None else self.battery) / 10.0


_SIP_HEAD = struct.Struct("<HHhhhBHhHBB")  # XPOS … SONAR COUNT, offsets 4..22
# The optional trailing fields, read in order only while bytes remain.
_SIP_TAIL: tuple[tuple[str, struct.Struct], ...] = tuple(
    (name, struct.Struct("<" + code))
    for name, code in (
        ("grip_state", "B"),
        ("anport", "B"),
        ("analog", "B"),
        ("digin", "B"),
        ("digout", "B"),
        ("battery_x10", "h"),
        ("charge_state", "B"),
        ("rotvel", "h"),
        ("fault_flags", "H"),
        ("latvel", "h"),
        ("temperature", "b"),
        ("state_of_charge", "B"),
        ("uc_time", "I"),
        ("flags3", "I"),
    )
)
_SONAR = struct.Struct("<BH")


def parse_sip(packet: bytes) -> Sip:
    """The standard SIP (type 0x32 or 0x33) of a full wire packet."""
    body = _payload(packet, "SIP")
    kind = body[0]
    if kind not in SIP_TYPES:
        raise ArcosError(f"packet type 0x{kind:02X} is not a SIP (0x32/0x33)")
    if len(body) < 1 + _SIP_HEAD.size:
        raise ArcosError(f"SIP of {len(body)} bytes is shorter than its fixed part ({1 + _SIP_HEAD.size})")
    x, y, th, lv, rv, batt, stall, control, flags, compass, nsonar = _SIP_HEAD.unpack_from(body, 1)
    off = 1 + _SIP_HEAD.size
    if len(body) < off + 3 * nsonar:
        raise ArcosError(f"SIP announces {nsonar} sonar readings but has room for {(len(body) - off) // 3}")
    sonars = tuple(_SONAR.unpack_from(body, off + 3 * i) for i in range(nsonar))
    off += 3 * nsonar
    tail: dict[str, int] = {}
    for name, st in _SIP_TAIL:
        if off + st.size > len(body):
            break
        tail[name] = st.unpack_from(body, off)[0]
        off += st.size
    return Sip(
        kind == PacketType.SIP_MOVING,
        x,
        y,
        th,
        lv,
        rv,
        batt,
        stall,
        control,
        flags,
        compass,
        sonars,
        **tail,
    )


def encode_sip(sip: Sip) -> bytes:
    """The wire packet of a SIP (the emulator's side). Trailing fields go out up to the first None."""
    kind = PacketType.SIP_MOVING if sip.moving else PacketType.SIP_STOPPED
    if len(sip.sonars) > 255:
        raise ArcosError(f"{len(sip.sonars)} sonar readings do not fit in one SIP")
    try:
        parts = [
            bytes((kind,)),
            _SIP_HEAD.pack(
                sip.xpos & 0xFFFF,
                sip.ypos & 0xFFFF,
                _s16(sip.thpos & 0xFFFF),
                sip.left_vel,
                sip.right_vel,
                sip.battery,
                sip.stall_bumpers,
                sip.control,
                sip.flags,
                sip.compass,
                len(sip.sonars),
            ),
        ]
        parts.extend(_SONAR.pack(number, rng) for number, rng in sip.sonars)
        for name, st in _SIP_TAIL:
            value = getattr(sip, name)
            if value is None:
                break
            parts.append(st.pack(value))
    except struct.error as err:
        raise ArcosError(f"SIP field out of range: {err}") from None
    return frame(b"".join(parts))


# ------------------------------------------------------------------------------------------ CONFIGpac

# (field, kind): z NUL-terminated string, b u8, s8, u uint16, s16 int16, u32 — in wire order.
_CONFIG_LAYOUT: tuple[tuple[str, str], ...] = (
    ("robot_type", "z"),
    ("subtype", "z"),
    ("serial_number", "z"),
    ("four_mots", "b"),
    ("rot_vel_top", "u"),
    ("trans_vel_top", "u"),
    ("rot_acc_top", "u"),
    ("trans_acc_top", "u"),
    ("pwm_max", "u"),
    ("name", "z"),
    ("sip_cycle", "b"),
    ("host_baud", "b"),
    ("aux1_baud", "b"),
    ("has_gripper", "u"),
    ("front_sonar", "u"),
    ("rear_sonar", "b"),
    ("low_battery", "u"),
    ("rev_count", "u"),
    ("watchdog", "u"),
    ("p2mpacs", "b"),
    ("stall_val", "u"),
    ("stall_count", "u"),
    ("joy_vel", "u"),
    ("joy_rvel", "u"),
    ("rot_vel_max", "u"),
    ("trans_vel_max", "u"),
    ("rot_accel", "u"),
    ("rot_decel", "u"),
    ("rot_kp", "u"),
    ("rot_kv", "u"),
    ("rot_ki", "u"),
    ("trans_accel", "u"),
    ("trans_decel", "u"),
    ("trans_kp", "u"),
    ("trans_kv", "u"),
    ("trans_ki", "u"),
    ("front_bumps", "b"),
    ("rear_bumps", "b"),
    ("charger", "b"),
    ("sonar_cycle", "b"),
    ("autobaud", "b"),
    ("has_gyro", "b"),
    ("drift_factor", "s16"),
    ("aux2_baud", "b"),
    ("aux3_baud", "b"),
    ("ticks_mm", "u"),
    ("shutdown_volts", "u"),
    ("firmware_version", "z"),
    ("gyro_cw", "u"),
    ("gyro_ccw", "u"),
    ("kinematics_delay", "b"),
    ("lat_vel_top", "u"),
    ("lat_acc_top", "u"),
    ("lat_vel_max", "u"),
    ("lat_accel", "u"),
    ("lat_decel", "u"),
    ("powerbot_charge_threshold", "u"),
    ("pdb_port", "b"),
    ("gyro_rate_limit", "u"),
    ("high_temp_shutdown", "s8"),
    ("power_bits", "u"),
    ("battery_type", "b"),
    ("soc_low", "u"),
    ("soc_shutdown", "u"),
    ("bootloader_version", "z"),
    ("config_flags", "u32"),
    ("gyro_fw_version", "s16"),
)
_CONFIG_STRUCTS: dict[str, struct.Struct] = {
    "b": struct.Struct("<B"),
    "s8": struct.Struct("<b"),
    "u": struct.Struct("<H"),
    "s16": struct.Struct("<h"),
    "u32": struct.Struct("<I"),
}


@dataclass(frozen=True, slots=True)
class ConfigPac:
    """The CONFIGpac (type 0x20), the robot's FLASH parameters. Older firmware stops partway:
    the fields it did not send are None. Speeds in mm/s and deg/s, accelerations per second,
    SipCycle and Watchdog in ms, LowBattery in 0.1 V, AutoBaud 2 = the host may switch baud."""

    robot_type: str | None = None
    subtype: str | None = None
    serial_number: str | None = None
    four_mots: int | None = None
    rot_vel_top: int | None = None
    trans_vel_top: int | None = None
    rot_acc_top: int | None = None
    trans_acc_top: int | None = None
    pwm_max: int | None = None
    name: str | None = None
    sip_cycle: int | None = None
    host_baud: int | None = None
    aux1_baud: int | None = None
    has_gripper: int | None = None
    front_sonar: int | None = None
    rear_sonar: int | None = None
    low_battery: int | None = None
    rev_count: int | None = None
    watchdog: int | None = None
    p2mpacs: int | None = None
    stall_val: int | None = None
    stall_count: int | None = None
    joy_vel: int | None = None
    joy_rvel: int | None = None
    rot_vel_max: int | None = None
    trans_vel_max: int | None = None
    rot_accel: int | None = None
    rot_decel: int | None = None
    rot_kp: int | None = None
    rot_kv: int | None = None
    rot_ki: int | None = None
    trans_accel: int | None = None
    trans_decel: int | None = None
    trans_kp: int | None = None
    trans_kv: int | None = None
    trans_ki: int | None = None
    front_bumps: int | None = None
    rear_bumps: int | None = None
    charger: int | None = None
    sonar_cycle: int | None = None
    autobaud: int | None = None
    has_gyro: int | None = None
    drift_factor: int | None = None
    aux2_baud: int | None = None
    aux3_baud: int | None = None
    ticks_mm: int | None = None
    shutdown_volts: int | None = None
    firmware_version: str | None = None
    gyro_cw: int | None = None
    gyro_ccw: int | None = None
    kinematics_delay: int | None = None
    lat_vel_top: int | None = None
    lat_acc_top: int | None = None
    lat_vel_max: int | None = None
    lat_accel: int | None = None
    lat_decel: int | None = None
    powerbot_charge_threshold: int | None = None
    pdb_port: int | None = None
    gyro_rate_limit: int | None = None
    high_temp_shutdown: int | None = None
    power_bits: int | None = None
    battery_type: int | None = None
    soc_low: int | None = None
    soc_shutdown: int | None = None
    bootloader_version: str | None = None
    config_flags: int | None = None
    gyro_fw_version: int | None = None

    def present(self) -> dict[str, Any]:
        """The fields the firmware sent, in wire order."""
        return {name: getattr(self, name) for name, _ in _CONFIG_LAYOUT if getattr(self, name) is not None}


assert [f.name for f in fields(ConfigPac)] == [name for name, _ in _CONFIG_LAYOUT]


def _cstring(body: memoryview | bytes, off: int) -> tuple[str, int] | None:
    """A NUL-terminated string at `off` and the offset after it; None when it has no NUL."""
    raw = bytes(body[off:])
    nul = raw.find(b"\x00")
    if nul < 0:
        return None
    return raw[:nul].decode("latin-1"), off + nul + 1


def parse_config(packet: bytes) -> ConfigPac:
    """A CONFIGpac, read field by field as long as bytes remain (older firmware sends fewer)."""
    body = _payload(packet, "CONFIGpac")
    if body[0] != PacketType.CONFIG:
        raise ArcosError(f"packet type 0x{body[0]:02X} is not a CONFIGpac (0x20)")
    values: dict[str, Any] = {}
    off = 1
    for name, kind in _CONFIG_LAYOUT:
        if kind == "z":
            got = _cstring(body, off)
            if got is None:
                break
            values[name], off = got
        else:
            st = _CONFIG_STRUCTS[kind]
            if off + st.size > len(body):
                break
            values[name] = st.unpack_from(body, off)[0]
            off += st.size
    return ConfigPac(**values)


def encode_config(config: ConfigPac) -> bytes:
    """The CONFIGpac wire packet (the emulator's side), up to the first field that is None."""
    parts = [bytes((PacketType.CONFIG,))]
    try:
        for name, kind in _CONFIG_LAYOUT:
            value = getattr(config, name)
            if value is None:
                break
            if kind == "z":
                parts.append(str(value).encode("latin-1") + b"\x00")
            else:
                parts.append(_CONFIG_STRUCTS[kind].pack(value))
    except (struct.error, UnicodeEncodeError) as err:
        raise ArcosError(f"CONFIGpac field out of range: {err}") from None
    return frame(b"".join(parts))


# ---------------------------------------------------------------------------------------- SYNC2 reply


@dataclass(frozen=True, slots=True)
class RobotIdentity:
    """The SYNC2 reply: e.g. ("MobileSim", "Pioneer", "p3dx")."""

    name: str
    robot_class: str
    subclass: str


def parse_sync2(packet: bytes) -> RobotIdentity:
    body = bytes(_payload(packet, "SYNC2 reply"))
    if body[0] != PacketType.SYNC2:
        raise ArcosError(f"packet type 0x{body[0]:02X} is not a SYNC2 reply")
    parts = body[1:].split(b"\x00")
    if len(parts) < 3:
        raise ArcosError(f"SYNC2 reply holds {len(parts)} strings, not name, class and subclass")
    name, cls, sub = (p.decode("latin-1").strip() for p in parts[:3])
    return RobotIdentity(name, cls, sub)


def encode_sync2(identity: RobotIdentity) -> bytes:
    strings = (identity.name, identity.robot_class, identity.subclass)
    return frame(bytes((PacketType.SYNC2,)) + b"".join(s.encode("latin-1") + b"\x00" for s in strings))


def encode_sync_echo(number: int) -> bytes:
    """A server in its wait state echoes SYNC0 and SYNC1 exactly."""
    if number not in (SYNC0, SYNC1):
        raise ArcosError(f"only SYNC0 and SYNC1 are echoed, not {number}")
    return encode(number)


# ------------------------------------------------------------------------------------ robot parameters


@dataclass(frozen=True, slots=True)
class RobotParams:
    """ARIA's per-model conversion factors (params/p3dx.p, params/p3dx-sh.p)."""

    subclass: str
    dist_conv: float  # mm per XPOS/YPOS unit
    angle_conv: float = ANGLE_UNIT_RAD  # rad per THPOS unit
    vel_conv: float = 1.0  # mm/s per wheel-speed unit
    range_conv: float = 1.0  # mm per sonar unit
    diff_conv: float = 0.0056  # ω = (R − L) / 2 × diff_conv, rad/s per mm/s
    vel2_divisor: int = 20  # mm/s per VEL2 unit
    front_bumpers: int = 5
    rear_bumpers: int = 5

    @property
    def track_m(self) -> float:
        """The effective wheel track that diff_conv implies (≈ 0.357 m)."""
        return 2.0 / self.diff_conv / 1000.0


PARAMS: Final[dict[str, RobotParams]] = {
    # The old H8 controller counts in 0.485 mm units; the SH2 (ARCOS) robots in millimetres.
    "p3dx": RobotParams("p3dx", dist_conv=0.485),
    "p3dx-sh": RobotParams("p3dx-sh", dist_conv=1.0),
}


def params_for(subclass: str) -> RobotParams:
    """The parameters of a SYNC2 subclass (ARIA lowercases it)."""
    try:
        return PARAMS[subclass.strip().lower()]
    except KeyError:
        raise ArcosError(f"unknown robot subclass {subclass!r}; known: {', '.join(sorted(PARAMS))}") from None


# ------------------------------------------------------------------------------------------- odometry


class OdometryIntegrator:
    """Pose from successive SIPs: unwraps the 15-bit XPOS/YPOS counters and the heading.

    The first SIP reads as the origin (or as the pose a `reset()` before it gave); each later one
    adds the change since the previous SIP. The counted XPOS/YPOS changes are along the firmware's
    axes, so the heading counts from the firmware's own and the host frame turns both together: a
    robot that connects facing 90° in its firmware's frame (its odometry runs on while powered, past
    a client's restart) and drives straight ahead reads straight ahead, not sideways.
    A change is unwrapped to the nearest representative modulo 2**15 (±16384 units, ±7.9 m on a
    p3dx, ±16 m on a p3dx-sh per SIP), so fast motion is kept, not discarded as p2os does. The counts
    are summed as integers, so long runs do not drift. `reset()` re-zeroes the pose on the host side:
    SIPs already on the wire carry the old counters, so a firmware SETO could not be told apart from
    motion.
    """

    __slots__ = ("_first", "_frame", "_last", "_th_units", "_x_units", "_y_units", "params")

    def __init__(self, params: RobotParams) -> None:
        self.params = params
        self._last: tuple[int, int, int] | None = None
        self._x_units = 0
        self._y_units = 0
        self._th_units = 0
        self._frame = Pose2D()  # the firmware's accumulated frame in the host frame
        self._first = Pose2D()  # what the first SIP reads

    @classmethod
    def for_subclass(cls, subclass: str) -> OdometryIntegrator:
        return cls(params_for(subclass))

    @property
    def started(self) -> bool:
        return self._last is not None

    def _raw_pose(self) -> Pose2D:
        p = self.params
        return Pose2D(
            self._x_units * p.dist_conv / 1000.0,
            self._y_units * p.dist_conv / 1000.0,
            wrap_angle(self._th_units * p.angle_conv),
        )

    @property
    def pose(self) -> Pose2D:
        return self._frame.compose(self._raw_pose())

    def update(self, sip: Sip) -> Pose2D:
        x, y, th = sip.xpos & 0x7FFF, sip.ypos & 0x7FFF, sip.thpos
        if self._last is None:
            self._th_units = th  # the firmware's heading, whose axes the counted changes are along
            self._last = (x, y, th)
            self._set_frame(self._first)
            return self.pose
        lx, ly, lth = self._last
        self._x_units += ((x - lx + 0x4000) & 0x7FFF) - 0x4000
        self._y_units += ((y - ly + 0x4000) & 0x7FFF) - 0x4000
        self._th_units += ((th - lth + 2048) % 4096) - 2048
        self._last = (x, y, th)
        return self.pose

    def reset(self, pose: Pose2D | None = None) -> None:
        """From now on the current position reads `pose` (default the origin); before the first SIP,
        the first SIP's does."""
        target = pose if pose is not None else Pose2D()
        if self._last is None:
            self._first = target
        else:
            self._set_frame(target)

    def _set_frame(self, target: Pose2D) -> None:
        """The host frame in which the current raw pose reads `target`: frame ⊕ raw = target."""
        self._frame = target.compose(self._raw_pose().inverse())

    def velocities(self, sip: Sip) -> tuple[float, float]:
        """(v m/s, ω rad/s) of a SIP: ROTVEL when the firmware sends it, else from the wheel speeds."""
        p = self.params
        left, right = sip.left_vel * p.vel_conv, sip.right_vel * p.vel_conv
        v = (left + right) / 2.0 / 1000.0
        if sip.rotvel is not None:
            omega = math.radians(sip.rotvel / 10.0)
        else:
            omega = (right - left) / 2.0 * p.diff_conv
        return v, omega
