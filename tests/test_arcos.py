"""The ARCOS codec: the reference's worked byte examples, framing under abuse, SIP/CONFIGpac/SYNC2,
and odometry unwrapping."""

from __future__ import annotations

import itertools
import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from glassbot.drivers import arcos
from glassbot.drivers.arcos import Command
from glassbot.errors import ProtocolError
from glassbot.types import Pose2D

# (command, argument, bytes on the wire) from docs/protocols/arcos_p3dx.md §1 "Worked examples".
WORKED_EXAMPLES = [
    (Command.PULSE, None, "FA FB 03 00 00 00"),
    (Command.OPEN, None, "FA FB 03 01 00 01"),
    (Command.CLOSE, None, "FA FB 03 02 00 02"),
    (Command.ENABLE, 1, "FA FB 06 04 3B 01 00 05 3B"),
    (Command.VEL, 200, "FA FB 06 0B 3B C8 00 D3 3B"),
    (Command.RVEL, -30, "FA FB 06 15 1B 1E 00 33 1B"),
    (Command.STOP, None, "FA FB 03 1D 00 1D"),
    (Command.E_STOP, None, "FA FB 03 37 00 37"),
    (Command.SETA, -300, "FA FB 06 05 1B 2C 01 31 1C"),
    (Command.CONFIG, 1, "FA FB 06 12 3B 01 00 13 3B"),
    (Command.HOSTBAUD, 2, "FA FB 06 32 3B 02 00 34 3B"),
    (Command.SAY, bytes([0x0A, 0x3C, 0x0A, 0x00]), "FA FB 09 0F 2B 04 0A 3C 0A 00 4F 3F"),
    (Command.VEL2, arcos.vel2_arg(10, -5), "FA FB 06 20 3B FB 0A 1B 45"),
    (Command.VEL2, arcos.vel2_arg(-10, 5), "FA FB 06 20 1B FB 09 1B 24"),
]

# The reference's minimal example SIP (x=1000, y=−500, θ=1024, L=150, R=250, 13.0 V, 2 sonars, ROTVEL 160).
EXAMPLE_SIP = bytes.fromhex(
    "FA FB 28 32 E8 03 0C FE 00 04 96 00 FA 00 82 00 00 00 00 1F 00 00 02"
    " 00 C4 09 07 88 13 00 00 00 FF 00 82 00 00 A0 00 00 00 8C 67"
)


@pytest.mark.parametrize(("command", "arg", "wire"), WORKED_EXAMPLES)
def test_worked_examples_encode_byte_for_byte(command: int, arg: int | bytes | None, wire: str) -> None:
    assert arcos.encode(command, arg) == bytes.fromhex(wire)


@pytest.mark.parametrize(("command", "arg", "wire"), WORKED_EXAMPLES)
def test_the_robot_decodes_the_worked_examples_back(command: int, arg: int | bytes | None, wire: str) -> None:
    decoded = arcos.parse_command(bytes.fromhex(wire))
    assert decoded == arcos.CommandPacket(command, arg)


def test_vel2_words_split_back_into_the_wheels() -> None:
    assert arcos.vel2_split(arcos.vel2_arg(10, -5)) == (10, -5)
    assert arcos.vel2_split(arcos.vel2_arg(-10, 5)) == (-10, 5)
    assert arcos.vel2_arg(-10, 5) == -2555  # the int16 0xF605, sent as 0x1B and 2555


@given(st.integers(-128, 127), st.integers(-128, 127))
def test_vel2_round_trips_through_the_wire(left: int, right: int) -> None:
    decoded = arcos.parse_command(arcos.encode(Command.VEL2, arcos.vel2_arg(left, right)))
    assert isinstance(decoded.arg, int)
    assert arcos.vel2_split(decoded.arg) == (left, right)


def test_checksum_pairs_high_byte_first_and_xors_an_odd_byte() -> None:
    assert arcos.checksum(b"\x0b\x3b\xc8\x00") == 0xD33B
    assert arcos.checksum(b"\x01") == 0x0001
    assert arcos.checksum(b"\x12\x34\x56") == 0x1234 ^ 0x56
    assert arcos.checksum(b"\x20\x3b\xfb\x0a") == 0x1B45  # the sum overflows 16 bits


def test_string_arguments_take_a_length_byte() -> None:
    assert arcos.encode(Command.SAY, "AB") == arcos.frame(b"\x0f\x2b\x02AB")


@pytest.mark.parametrize(
    ("command", "arg"),
    [(Command.VEL, 0x10000), (Command.VEL, -0x10000), (256, None), (-1, None), (Command.SAY, "x" * 200)],
)
def test_unencodable_commands_are_protocol_errors(command: int, arg: int | str | None) -> None:
    with pytest.raises(ProtocolError):
        arcos.encode(command, arg)


def test_p2os_style_seto_without_a_value_decodes_as_bare() -> None:
    assert arcos.parse_command(arcos.frame(b"\x07\x3b")) == arcos.CommandPacket(Command.SETO)


def test_a_string_whose_length_byte_lies_is_rejected() -> None:
    with pytest.raises(arcos.ArcosError, match="length"):
        arcos.parse_command(arcos.frame(b"\x0f\x2b\x05AB"))


# --------------------------------------------------------------------------------------------- SIP


def test_example_sip_parses_to_every_field() -> None:
    sip = arcos.parse_sip(EXAMPLE_SIP)
    assert (sip.xpos, arcos._s16(sip.ypos), sip.thpos) == (1000, -500, 1024)
    assert (sip.left_vel, sip.right_vel) == (150, 250)
    assert sip.battery_volts == pytest.approx(13.0)
    assert sip.motors_enabled and sip.flags == 0x1F and not sip.stalled and not sip.moving
    assert sip.sonars == ((0, 2500), (7, 5000))
    tail = (sip.digin, sip.battery_x10, sip.charge_state, sip.rotvel, sip.fault_flags)
    assert tail == (255, 130, 0, 160, 0)
    assert sip.latvel is None and sip.temperature is None and sip.flags3 is None
    assert arcos.encode_sip(sip) == EXAMPLE_SIP


def test_stall_and_bumper_bits() -> None:
    sip = arcos.parse_sip(arcos.encode_sip(_sip(stall_bumpers=0x0100 | (1 << 11) | (1 << 2))))
    assert sip.right_stall and not sip.left_stall and sip.stalled
    assert sip.front_bumpers(5) == (False, False, True, False, False)
    assert sip.rear_bumpers(5) == (False, True, False, False, False)


def _sip(**kw: object) -> arcos.Sip:
    base: dict[str, object] = {
        "moving": False,
        "xpos": 0,
        "ypos": 0,
        "thpos": 0,
        "left_vel": 0,
        "right_vel": 0,
        "battery": 130,
        "stall_bumpers": 0,
        "control": 0,
        "flags": 1,
        "compass": 0,
    }
    base.update(kw)
    return arcos.Sip(**base)  # type: ignore[arg-type]


TAIL_VALUES = {
    "grip_state": st.integers(0, 255),
    "anport": st.integers(0, 255),
    "analog": st.integers(0, 255),
    "digin": st.integers(0, 255),
    "digout": st.integers(0, 255),
    "battery_x10": st.integers(-32768, 32767),
    "charge_state": st.integers(0, 255),
    "rotvel": st.integers(-32768, 32767),
    "fault_flags": st.integers(0, 65535),
    "latvel": st.integers(-32768, 32767),
    "temperature": st.integers(-128, 127),
    "state_of_charge": st.integers(0, 255),
    "uc_time": st.integers(0, 2**32 - 1),
    "flags3": st.integers(0, 2**32 - 1),
}


@st.composite
def sips(draw: st.DrawFn) -> arcos.Sip:
    s16 = st.integers(-32768, 32767)
    n_tail = draw(st.integers(0, len(TAIL_VALUES)))
    tail = {name: draw(strategy) for name, strategy in list(TAIL_VALUES.items())[:n_tail]}
    return arcos.Sip(
        moving=draw(st.booleans()),
        xpos=draw(st.integers(0, 65535)),
        ypos=draw(st.integers(0, 65535)),
        thpos=draw(st.integers(-2048, 2047)),
        left_vel=draw(s16),
        right_vel=draw(s16),
        battery=draw(st.integers(0, 255)),
        stall_bumpers=draw(st.integers(0, 65535)),
        control=draw(s16),
        flags=draw(st.integers(0, 65535)),
        compass=draw(st.integers(0, 255)),
        sonars=tuple(draw(st.lists(st.tuples(st.integers(0, 31), st.integers(0, 65535)), max_size=32))),
        **tail,
    )


@given(sips())
def test_every_sip_round_trips_with_any_optional_tail(sip: arcos.Sip) -> None:
    assert arcos.parse_sip(arcos.encode_sip(sip)) == sip


@pytest.mark.parametrize(
    ("packet", "match"),
    [
        (arcos.frame(b"\x20abc"), "not a SIP"),
        (arcos.frame(b"\x32" + bytes(10)), "shorter"),
        (arcos.frame(b"\x32" + bytes(18) + b"\x05"), "sonar"),
        (EXAMPLE_SIP[:-1] + b"\x00", "checksum"),
        (EXAMPLE_SIP[:-3], "count"),
        (b"\xfa\xfb", "not an ARCOS packet"),
    ],
)
def test_malformed_sips_are_protocol_errors_that_say_what(packet: bytes, match: str) -> None:
    with pytest.raises(ProtocolError, match=match):
        arcos.parse_sip(packet)


# -------------------------------------------------------------------------------- CONFIGpac, SYNC2

FULL_CONFIG = arcos.ConfigPac(
    **{
        name: ("text-" + name if kind == "z" else 7)
        for name, kind in arcos._CONFIG_LAYOUT  # every field, strings and numbers
    }
)


def test_configpac_round_trips_every_field() -> None:
    packet = arcos.encode_config(FULL_CONFIG)
    assert packet[3] == 0x20
    assert arcos.parse_config(packet) == FULL_CONFIG


# The CONFIGpac field by field as the ARCOS manual's table lists it (Pioneer 3 Operations Manual,
# "CONFIGpac and CONFIG Command"; P3/P2 AROS manual pp.48-50; docs/protocols/arcos_p3dx.md §4), written
# here by hand and on purpose not from arcos._CONFIG_LAYOUT: (field, struct code or "z" for a
# NUL-terminated string, a value). Every number is different, so two fields swapped in the codec
# cannot pass.
MANUAL_CONFIGPAC: list[tuple[str, str, int | str]] = [
    ("robot_type", "z", "Pioneer"),
    ("subtype", "z", "p3dx-sh"),
    ("serial_number", "z", "DX000001"),
    ("four_mots", "B", 0),
    ("rot_vel_top", "H", 360),
    ("trans_vel_top", "H", 1500),
    ("rot_acc_top", "H", 301),
    ("trans_acc_top", "H", 2000),
    ("pwm_max", "H", 1001),
    ("name", "z", "glassbot-sim"),
    ("sip_cycle", "B", 100),
    ("host_baud", "B", 1),
    ("aux1_baud", "B", 2),
    ("has_gripper", "H", 3),
    ("front_sonar", "H", 4),
    ("rear_sonar", "B", 5),
    ("low_battery", "H", 115),
    ("rev_count", "H", 16570),
    ("watchdog", "H", 2001),
    ("p2mpacs", "B", 6),
    ("stall_val", "H", 201),
    ("stall_count", "H", 102),
    ("joy_vel", "H", 302),
    ("joy_rvel", "H", 51),
    ("rot_vel_max", "H", 99),
    ("trans_vel_max", "H", 1002),
    ("rot_accel", "H", 98),
    ("rot_decel", "H", 97),
    ("rot_kp", "H", 41),
    ("rot_kv", "H", 21),
    ("rot_ki", "H", 7),
    ("trans_accel", "H", 303),
    ("trans_decel", "H", 601),
    ("trans_kp", "H", 42),
    ("trans_kv", "H", 22),
    ("trans_ki", "H", 8),
    ("front_bumps", "B", 9),
    ("rear_bumps", "B", 10),
    ("charger", "B", 11),
    ("sonar_cycle", "B", 40),
    ("autobaud", "B", 12),
    ("has_gyro", "B", 13),
    ("drift_factor", "h", -14),
    ("aux2_baud", "B", 15),
    ("aux3_baud", "B", 16),
    ("ticks_mm", "H", 128),
    ("shutdown_volts", "H", 105),
    ("firmware_version", "z", "2.8"),
    ("gyro_cw", "H", 17),
    ("gyro_ccw", "H", 18),
    ("kinematics_delay", "B", 19),
    ("lat_vel_top", "H", 20),
    ("lat_acc_top", "H", 23),
    ("lat_vel_max", "H", 24),
    ("lat_accel", "H", 25),
    ("lat_decel", "H", 26),
    ("powerbot_charge_threshold", "H", 27),
    ("pdb_port", "B", 28),
    ("gyro_rate_limit", "H", 29),
    ("high_temp_shutdown", "b", -30),
    ("power_bits", "H", 31),
    ("battery_type", "B", 32),
    ("soc_low", "H", 33),
    ("soc_shutdown", "H", 34),
    ("bootloader_version", "z", "boot-1"),
    ("config_flags", "I", 0x01020304),
    ("gyro_fw_version", "h", -35),
]


def _manual_configpac_bytes() -> bytes:
    body = [b"\x20"]
    for _, code, value in MANUAL_CONFIGPAC:
        body.append(f"{value}".encode() + b"\x00" if code == "z" else struct.pack("<" + code, value))
    return arcos.frame(b"".join(body))


def test_configpac_bytes_follow_the_manuals_table() -> None:
    numbers = [v for _, code, v in MANUAL_CONFIGPAC if code != "z"]
    assert len(set(numbers)) == len(numbers)  # the fixture itself: no two fields alike
    values = {name: value for name, _, value in MANUAL_CONFIGPAC}
    wire = _manual_configpac_bytes()
    assert arcos.encode_config(arcos.ConfigPac(**values)) == wire
    assert arcos.parse_config(wire).present() == values
    # A few absolute offsets from the table (from the 0xFA byte): the strings, then the five tops.
    strings = b"\x20Pioneer\x00p3dx-sh\x00DX000001\x00"
    assert wire[3:40] == strings + bytes.fromhex("00 6801 DC05 2D01 D007 E903")


def test_older_firmware_configpac_stops_partway() -> None:
    short = arcos.ConfigPac(
        robot_type="Pioneer", subtype="p3dx-sh", serial_number="X1", four_mots=0, rot_vel_top=300
    )
    cfg = arcos.parse_config(arcos.encode_config(short))
    assert cfg == short
    assert cfg.watchdog is None and cfg.autobaud is None


def test_a_configpac_cut_inside_a_string_keeps_what_came_before() -> None:
    cfg = arcos.parse_config(arcos.frame(b"\x20Pioneer\x00p3dx-s"))
    assert cfg.robot_type == "Pioneer" and cfg.subtype is None


def test_sync2_reply_names_the_robot() -> None:
    reply = arcos.frame(b"\x02MobileSim\x00Pioneer\x00p3dx\x00")
    identity = arcos.parse_sync2(reply)
    assert identity == arcos.RobotIdentity("MobileSim", "Pioneer", "p3dx")
    assert arcos.encode_sync2(identity) == reply
    with pytest.raises(ProtocolError, match="strings"):
        arcos.parse_sync2(arcos.frame(b"\x02MobileSim\x00"))


def test_sync_echoes_are_the_commands_themselves() -> None:
    assert arcos.encode_sync_echo(0) == bytes.fromhex("FA FB 03 00 00 00")
    assert arcos.encode_sync_echo(1) == bytes.fromhex("FA FB 03 01 00 01")


# ------------------------------------------------------------------------------------------ framing

VALID = [arcos.encode(c, a) for c, a, _ in WORKED_EXAMPLES] + [EXAMPLE_SIP]


def _chunked(data: bytes, cuts: list[int]) -> list[bytes]:
    points = sorted({c % (len(data) + 1) for c in cuts})
    edges = [0, *points, len(data)]
    return [data[a:b] for a, b in itertools.pairwise(edges)]


@settings(max_examples=300)
@given(st.binary(max_size=2000), st.lists(st.integers(0, 5000), max_size=20))
def test_framer_survives_any_bytes(data: bytes, cuts: list[int]) -> None:
    framer = arcos.Framer()
    out = []
    for chunk in _chunked(data, cuts):
        out += framer.feed(chunk)
        assert len(framer._buf) <= arcos.MAX_PACKET  # bounded between calls
    out += framer.expire()
    for packet in out:
        assert arcos.checksum(packet[3:-2]) == int.from_bytes(packet[-2:], "big")
        assert packet[2] + 3 == len(packet)


garbage = st.binary(max_size=40).map(lambda b: b.replace(b"\xfa", b"\x00"))


@settings(max_examples=300)
@given(
    st.lists(st.tuples(garbage, st.sampled_from(VALID)), max_size=12),
    garbage,
    st.lists(st.integers(0, 5000), max_size=30),
)
def test_framer_finds_every_packet_between_garbage_in_any_chunking(
    pairs: list[tuple[bytes, bytes]], tail: bytes, cuts: list[int]
) -> None:
    stream = b"".join(g + p for g, p in pairs) + tail
    framer = arcos.Framer()
    out = [p for chunk in _chunked(stream, cuts) for p in framer.feed(chunk)]
    assert out == [p for _, p in pairs]
    assert framer.garbage_bytes == sum(len(g) for g, _ in pairs) + len(tail)


def test_bad_checksums_and_counts_are_dropped_and_counted() -> None:
    framer = arcos.Framer()
    corrupt = EXAMPLE_SIP[:-1] + bytes((EXAMPLE_SIP[-1] ^ 1,))
    stream = corrupt + b"\xfa\xfb\x02\x00\x00" + b"\xfa\xfb\xfa" + EXAMPLE_SIP
    assert framer.feed(stream) == [EXAMPLE_SIP]
    assert framer.bad_checksum == 1
    assert framer.bad_count == 2  # count 2, and count 0xFA
    assert framer.dropped == 3


def test_a_false_header_does_not_swallow_the_packet_inside_it() -> None:
    framer = arcos.Framer()
    # FA FB 10: a header that claims 19 bytes; the real packet starts inside them.
    assert framer.feed(b"\xfa\xfb\x10" + EXAMPLE_SIP) == [EXAMPLE_SIP]
    assert framer.bad_checksum == 1


def test_expire_gives_up_a_stalled_partial_packet() -> None:
    framer = arcos.Framer()
    sync0 = arcos.encode(0)
    assert framer.feed(b"\xfa\xfb\xf0" + sync0) == []  # waiting for 243 more bytes
    assert framer.partial
    assert framer.expire() == [sync0]
    assert framer.expired == 1 and not framer.partial


# ----------------------------------------------------------------------------------------- odometry


def _sip_at(x_units: int, y_units: int, th_units: int, **kw: object) -> arcos.Sip:
    return _sip(xpos=x_units & 0xFFFF, ypos=y_units & 0xFFFF, thpos=((th_units + 2048) % 4096) - 2048, **kw)


def test_the_first_sip_reads_the_origin_whatever_the_firmware_counted_before() -> None:
    odo = arcos.OdometryIntegrator.for_subclass("p3dx-sh")
    assert odo.update(_sip_at(12345, -2222, 1000)) == Pose2D(0.0, 0.0, 0.0)
    pose = odo.update(_sip_at(12345, -2222, 1000 + 1024))  # a quarter turn on the spot
    assert (pose.x, pose.y, pose.theta) == pytest.approx((0.0, 0.0, math.pi / 2))


def test_a_robot_whose_firmware_faces_sideways_at_connect_reads_straight_ahead_as_straight_ahead() -> None:
    # A P3-DX counts its odometry from power-on: a client that restarts (the daemon after a crash)
    # connects to a robot facing +y in the firmware's frame. Half a metre ahead is +y there.
    odo = arcos.OdometryIntegrator.for_subclass("p3dx-sh")
    odo.update(_sip_at(3000, 4000, 1024))
    pose = odo.update(_sip_at(3000, 4500, 1024))
    assert (pose.x, pose.y, pose.theta) == pytest.approx((0.5, 0.0, 0.0), abs=1e-9)
    pose = odo.update(_sip_at(3000 - 300, 4500, 2048))  # turned left, then 0.3 m on (firmware -x)
    assert (pose.x, pose.y, pose.theta) == pytest.approx((0.5, 0.3, math.pi / 2), abs=1e-9)


def test_a_reset_before_the_first_sip_is_where_the_first_sip_reads() -> None:
    odo = arcos.OdometryIntegrator.for_subclass("p3dx-sh")
    odo.reset(Pose2D(2.0, 3.0, math.pi / 2))
    assert odo.update(_sip_at(500, 500, -1024)) == Pose2D(2.0, 3.0, math.pi / 2)
    pose = odo.update(_sip_at(500, 500 - 1000, -1024))  # 1 m ahead: firmware -y, host +y
    assert (pose.x, pose.y, pose.theta) == pytest.approx((2.0, 4.0, math.pi / 2), abs=1e-9)


@pytest.mark.parametrize(("subclass", "mm_per_unit"), [("p3dx", 0.485), ("p3dx-sh", 1.0), ("P3DX-SH", 1.0)])
def test_dist_conv_follows_the_subclass(subclass: str, mm_per_unit: float) -> None:
    odo = arcos.OdometryIntegrator.for_subclass(subclass)
    odo.update(_sip_at(0, 0, 0))
    assert odo.update(_sip_at(1000, 0, 0)).x == pytest.approx(mm_per_unit)


def test_unknown_subclass_is_a_protocol_error() -> None:
    with pytest.raises(ProtocolError, match="p3dx-sh"):
        arcos.params_for("seekurjr")


@pytest.mark.parametrize("subclass", ["p3dx", "p3dx-sh"])
def test_fast_driving_across_many_wraps_keeps_every_metre(subclass: str) -> None:
    """2 m/s for 100 m: the counters wrap many times; p2os would have discarded all of it."""
    params = arcos.params_for(subclass)
    odo = arcos.OdometryIntegrator(params)
    step_mm = 2000 * 0.1  # 2 m/s, one SIP every 100 ms
    for i in range(501):
        x_mm = i * step_mm
        odo.update(_sip_at(round(x_mm / params.dist_conv), 0, 0))
    assert odo.pose.x == pytest.approx(100.0, abs=0.001)


def test_heading_unwraps_across_the_half_turn() -> None:
    odo = arcos.OdometryIntegrator.for_subclass("p3dx-sh")
    th = 0
    odo.update(_sip_at(0, 0, th))
    for _ in range(40):  # 40 × 100 units = ~1 turn: crosses +2048 → −2048
        th += 100
        odo.update(_sip_at(0, 0, th))
    assert odo.pose.theta == pytest.approx(math.remainder(4000 * arcos.ANGLE_UNIT_RAD, 2 * math.pi))


@given(st.lists(st.tuples(st.integers(-16000, 16000), st.integers(-16000, 16000)), max_size=60))
def test_any_walk_within_half_the_counter_range_is_recovered_exactly(steps: list[tuple[int, int]]) -> None:
    odo = arcos.OdometryIntegrator.for_subclass("p3dx-sh")
    x = y = 0
    odo.update(_sip_at(x, y, 0))
    for dx, dy in steps:
        x, y = x + dx, y + dy
        odo.update(_sip_at(x, y, 0))
    assert (odo.pose.x, odo.pose.y) == pytest.approx((x / 1000.0, y / 1000.0), abs=1e-9)


def test_reset_rezeros_the_pose_and_keeps_integrating_in_the_new_frame() -> None:
    odo = arcos.OdometryIntegrator.for_subclass("p3dx-sh")
    odo.update(_sip_at(0, 0, 0))
    odo.update(_sip_at(1000, 0, 1024))  # at (1, 0) facing +y
    odo.reset()
    assert odo.pose.x == pytest.approx(0.0) and odo.pose.theta == pytest.approx(0.0)
    odo.update(_sip_at(1000, 500, 1024))  # 0.5 m along the firmware's +y: straight ahead now
    assert (odo.pose.x, odo.pose.y, odo.pose.theta) == pytest.approx((0.5, 0.0, 0.0), abs=1e-9)
    odo.reset(Pose2D(2.0, 3.0, 0.0))
    assert (odo.pose.x, odo.pose.y) == pytest.approx((2.0, 3.0))


def test_velocities_prefer_rotvel_and_fall_back_to_the_wheels() -> None:
    odo = arcos.OdometryIntegrator.for_subclass("p3dx-sh")
    v, omega = odo.velocities(_sip(left_vel=150, right_vel=250, rotvel=160))
    assert v == pytest.approx(0.2) and omega == pytest.approx(math.radians(16.0))
    v, omega = odo.velocities(_sip(left_vel=150, right_vel=250))
    assert omega == pytest.approx(50 * 0.0056)
