"""The CoLa-A codec: framing, tokens, and scan telegrams, on real telegrams and on hostile bytes."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from glassbot.drivers import cola_a
from glassbot.drivers.cola_a import Framer, TelegramError, frame, parse_scan, parse_scan_telegram
from glassbot.errors import ProtocolError
from tests import sick_data
from tests.sick_data import SICK_EXAMPLE

# ---------------------------------------------------------------------------------------------------
# Framing


def test_a_telegram_split_at_every_byte_position_comes_out_whole() -> None:
    wire = frame(SICK_EXAMPLE)
    for cut in range(len(wire) + 1):
        framer = Framer()
        assert framer.feed(wire[:cut]) + framer.feed(wire[cut:]) == [SICK_EXAMPLE], cut
        assert framer.buffered == 0


@sick_data.recorded
def test_a_telegram_fed_byte_by_byte_comes_out_once() -> None:
    framer = Framer()
    out: list[bytes] = []
    for b in frame(sick_data.derived_payloads()[0]):
        out += framer.feed(bytes([b]))
    assert out == [sick_data.derived_payloads()[0]]


@sick_data.recorded
def test_several_telegrams_in_one_read() -> None:
    payloads = [SICK_EXAMPLE, b"sEA LMDscandata 1", *sick_data.derived_payloads()]
    assert Framer().feed(b"".join(frame(p) for p in payloads)) == payloads


def test_garbage_before_stx_is_dropped_and_counted() -> None:
    framer = Framer()
    assert framer.feed(b"\x00\xffnoise" + frame(b"sAN Run 1") + b"tail") == [b"sAN Run 1"]
    assert framer.garbage_bytes == len(b"\x00\xffnoise") + len(b"tail")
    assert framer.buffered == 0
    assert framer.feed(frame(b"sAN Run 1")) == [b"sAN Run 1"]


def test_a_frame_cut_short_by_a_new_stx_is_dropped_and_the_next_one_kept() -> None:
    framer = Framer()
    truncated = frame(SICK_EXAMPLE)[:40]
    assert framer.feed(truncated + frame(b"sAN Run 1")) == [b"sAN Run 1"]
    assert framer.discarded_frames == 1


def test_an_overlong_frame_without_etx_is_bounded_and_the_framer_resyncs() -> None:
    framer = Framer(max_frame=1000)
    assert framer.feed(b"\x02" + b"A" * 5000) == []
    assert framer.buffered == 0
    assert framer.discarded_frames == 1
    assert framer.feed(b"BBB" + frame(b"sAN Run 1")) == [b"sAN Run 1"]


@sick_data.recorded
def test_the_framer_notices_cola_b() -> None:
    framer = Framer()
    (scan,) = sick_data.capture_scans()[:1]
    framer.feed(b"\x02\x02")
    framer.feed(b"\x02\x02" + scan[:10])
    assert framer.cola_b_seen


def test_frame_refuses_a_payload_it_cannot_carry() -> None:
    with pytest.raises(TelegramError):
        frame(b"sRA x \x03 y")


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=300), max_size=20))
def test_the_framer_takes_any_bytes_and_its_buffer_stays_bounded(chunks: list[bytes]) -> None:
    framer = Framer(max_frame=512)
    for chunk in chunks:
        for payload in framer.feed(chunk):
            assert 0x02 not in payload and 0x03 not in payload
        assert framer.buffered <= 512 + 300


@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(0, len(SICK_EXAMPLE) + 2), max_size=8))
def test_any_split_of_a_stream_gives_the_same_telegrams(cuts: list[int]) -> None:
    wire = frame(SICK_EXAMPLE) + frame(b"sAN Run 1")
    framer = Framer()
    out: list[bytes] = []
    prev = 0
    for cut in [*sorted(cuts), len(wire)]:
        out += framer.feed(wire[prev:cut])
        prev = cut
    assert out == [SICK_EXAMPLE, b"sAN Run 1"]


def test_a_frame_too_long_is_dropped_however_it_arrives() -> None:
    wire = b"\x02" + b"A" * 15 + b"\x03" + frame(b"ok")
    at_once, in_two = Framer(max_frame=10), Framer(max_frame=10)
    assert at_once.feed(wire) == [b"ok"]  # before: the long frame came out when it came in one read
    assert in_two.feed(wire[:12]) + in_two.feed(wire[12:]) == [b"ok"]
    assert at_once.discarded_frames == in_two.discarded_frames == 1


def test_a_run_of_stx_is_a_run_of_frames_cut_short() -> None:
    framer = Framer()
    assert framer.feed(b"\x02\x02\x02ab\x03\x02\x02c") == [b"ab"]
    assert (framer.discarded_frames, framer.garbage_bytes, framer.buffered) == (3, 3, 2)
    assert framer.feed(b"d\x03") == [b"cd"]


@settings(max_examples=300, deadline=None)
@given(
    st.binary(max_size=400).map(lambda b: bytes(b"\x02\x03aaaaaa"[x % 8] for x in b)),
    st.lists(st.integers(0, 400), max_size=10),
)
def test_payloads_and_counters_do_not_depend_on_how_junk_is_split(stream: bytes, cuts: list[int]) -> None:
    # Junk of STX, ETX and one other byte: every path of the framer (frames whole, cut short, too
    # long), at every split.
    whole = Framer(max_frame=10)
    expected = whole.feed(stream)
    split = Framer(max_frame=10)
    out: list[bytes] = []
    prev = 0
    for cut in [*sorted(c for c in cuts if c <= len(stream)), len(stream)]:
        out += split.feed(stream[prev:cut])
        prev = cut
    assert out == expected
    assert (split.discarded_frames, split.buffered) == (whole.discarded_frames, whole.buffered)
    # Every byte is a payload's, its STX and ETX, garbage, or still buffered.
    framed = sum(len(p) + 2 for p in expected)
    assert framed + whole.garbage_bytes + whole.buffered == len(stream)
    assert split.garbage_bytes == whole.garbage_bytes


# ---------------------------------------------------------------------------------------------------
# Tokens


def test_tokens_as_the_reference_writes_them() -> None:
    assert cola_a.hex_token(5000) == b"1388"
    assert cola_a.hex_token(0) == b"0"
    assert cola_a.int32_token(-450000) == b"FFF92230"
    assert cola_a.int32_token(2250000) == b"225510"
    assert cola_a.dec_token(5000) == b"+5000"
    assert cola_a.dec_token(-450000) == b"-450000"
    assert cola_a.float_token(1.0) == b"3F800000"
    assert cola_a.float_token(0.0) == b"00000000"
    assert cola_a.string_token("not defined") == b"B not defined"
    assert cola_a.angle_token(-45.0) == b"FFF92230"


def test_tokens_decode_in_both_host_and_device_styles() -> None:
    assert cola_a.decode_uint(b"1388", "f") == 5000
    assert cola_a.decode_uint(b"+5000", "f") == 5000
    assert cola_a.decode_int(b"FFF92230", "f") == -450000
    assert cola_a.decode_int(b"-450000", "f") == -450000
    assert cola_a.decode_int(b"225510", "f") == 2250000
    assert cola_a.decode_int(b"FE0C", "f", 16) == -500
    assert cola_a.decode_float(b"3F800000", "f") == 1.0


def test_a_string_may_contain_spaces() -> None:
    r = cola_a.AsciiReader(b"10 LMS10x_FieldEval 10 V1.36-21.10.2010")
    assert (r.string("name"), r.string("version")) == ("LMS10x_FieldEval", "V1.36-21.10.2010")
    r = cola_a.AsciiReader(b"B not defined 1")
    assert r.string("location") == "not defined"
    assert r.uint("next", 8) == 1
    r.finish("end")


@pytest.mark.parametrize(
    ("tok", "bits", "reason"),
    [
        (b"12G", 32, "invalid"),
        (b"+", 32, "invalid"),
        (b"10000", 16, "overflow"),
        (b"123456789", 32, "overflow"),
    ],
)
def test_a_bad_number_names_its_field(tok: bytes, bits: int, reason: str) -> None:
    with pytest.raises(TelegramError) as info:
        cola_a.decode_uint(tok, "scan counter", bits)
    assert info.value.field == "scan counter"
    assert info.value.reason == reason
    assert str(info.value).startswith("scan counter:")
    assert isinstance(info.value, ProtocolError) and isinstance(info.value, ValueError)


def test_commands_and_replies() -> None:
    payload = cola_a.encode_command("sMN", "SetAccessMode", b"03", b"F4724744")
    assert frame(payload) == b"\x02sMN SetAccessMode 03 F4724744\x03"
    tel = cola_a.parse_telegram(b"sAN mLMPsetscancfg 0 1388 1 1388 FFF92230 225510")
    assert (tel.kind, tel.name) == ("sAN", "mLMPsetscancfg")
    r = tel.reader()
    assert [r.uint("s", 8), r.uint("f", 32), r.uint("n", 16), r.uint("r", 32)] == [0, 5000, 1, 5000]
    assert (r.sint("start", 32), r.sint("stop", 32)) == (-450000, 2250000)
    sfa = cola_a.parse_telegram(b"sFA 11")
    assert sfa.kind == "sFA" and cola_a.parse_sfa(sfa.args) == 0x11  # hex: 17, invalid character


def test_sfa_is_a_cola_error_with_the_codes_name() -> None:
    err = cola_a.ColaError(0x0A, "sWN LMPoutputRange")
    assert (err.code, err.name) == (10, "VARIABLE_WRITE_ACCESSDENIED")
    assert "sFA A" in str(err) and "sWN LMPoutputRange" in str(err)


# ---------------------------------------------------------------------------------------------------
# Scans


def test_sicks_own_example_telegram() -> None:
    t = parse_scan_telegram(SICK_EXAMPLE)
    assert t.command == "sRA"
    assert (t.version, t.device_number, t.serial_number) == (1, 1, 0x89A27F)
    assert (t.telegram_counter, t.scan_counter) == (0x343, 0x347)
    assert (t.generation_us, t.transmission_us) == (0x27477BA9, 0x2747813B)
    assert (t.scan_frequency, t.measurement_frequency) == (5000, 360)
    scan = t.to_laser_scan(stamp=12.5)
    assert len(scan.ranges) == 21 and scan.ranges.dtype == np.float32
    assert scan.ranges[0] == pytest.approx(0x8A1 / 1000)
    assert scan.ranges[-1] == pytest.approx(0x906 / 1000)
    # +10° in the device frame is −80° in the robot frame; the step comes from the telegram.
    assert math.degrees(scan.angle_min) == pytest.approx(-80.0)
    assert math.degrees(scan.angle_increment) == pytest.approx(0.5)
    assert scan.intensities is None
    assert (scan.stamp, scan.scan_period, scan.time_increment) == (12.5, 0.02, pytest.approx(1 / 36000))


@sick_data.recorded
def test_the_mrs1000_telegram_with_three_echoes_and_8_bit_rssi() -> None:
    payload = sick_data.mrs1000_payload()
    t = parse_scan_telegram(payload)
    assert [c.name for c in t.channels16] == ["DIST1", "DIST2", "DIST3"]
    assert [(c.name, c.bits) for c in t.channels8] == [("RSSI1", 8), ("RSSI2", 8), ("RSSI3", 8)]
    assert all(len(c.values) == 1101 for c in (*t.channels16, *t.channels8))
    assert t.layer_angle == -500  # FE0C
    assert t.time is not None and (t.time.year, t.time.month, t.time.day) == (1970, 1, 1)
    scan = parse_scan(payload)
    assert math.degrees(scan.angle_min) == pytest.approx((0xFFF8C088 - 2**32) / 10000 - 90)
    assert math.degrees(scan.angle_increment) == pytest.approx(0.25)
    assert scan.intensities is not None and scan.intensities.max() <= 255
    np.testing.assert_array_equal(scan.intensities, t.channels8[0].values)
    assert cola_a.encode_scan(t) == payload  # the encoder writes exactly what the device wrote


@sick_data.recorded
def test_the_derived_lms111_telegrams() -> None:
    counters = []
    for payload in sick_data.derived_payloads():
        t = parse_scan_telegram(payload)
        scan = t.to_laser_scan()
        assert len(scan.ranges) == 541
        assert math.degrees(scan.angle_min) == pytest.approx(-135.0)
        assert math.degrees(scan.angle_increment) == pytest.approx(0.5)
        assert t.time is not None
        assert cola_a.encode_scan(t) == payload
        counters.append(t.scan_counter)
    assert counters == [4, 5, 6, 14]


def test_an_lms111_tail_with_device_name_and_time() -> None:
    # Head and tail as a real LMS111 sent them (Java sibtra.lms.ManejaLMS111); the 541 values between
    # are ours: 8-bit channels 0, position 0, name "Derecha", comment 0, time 1970-01-01 00:42:39,
    # 0x28870 = 166000 µs, event 0.
    head = (
        b"sRA LMDscandata 1 1 8D4C04 0 0 45FF 37 280F6 28A73 0 0 7 0 0 1388 168 0 1 "
        b"DIST1 3F800000 00000000 FFF92230 1388 21D"
    )
    values = b" ".join(b"%X" % v for v in range(100, 100 + 541))
    tail = b"0 0 1 7 Derecha 0 1 7B2 1 1 0 2A 27 28870 0"
    t = parse_scan_telegram(b" ".join((head, values, tail)))
    assert t.device_name == "Derecha" and t.comment is None and t.event is None
    assert t.time is not None
    assert (t.time.hour, t.time.minute, t.time.second, t.time.microsecond) == (0, 42, 39, 166000)
    np.testing.assert_array_equal(t.channels16[0].values, np.arange(100, 641))


def test_every_optional_block_round_trips() -> None:
    t = sick_data.every_block_telegram()
    payload = cola_a.encode_scan(t)
    sick_data.assert_same_telegram(parse_scan_telegram(payload), t)
    scan = parse_scan(payload)
    np.testing.assert_array_equal(scan.intensities, t.channels16[2].values)  # RSSI1, 16-bit
    assert scan.device_status == 2


def test_ranges_are_metres_with_zero_for_no_echo() -> None:
    payload = SICK_EXAMPLE.replace(b"8A1 8A5", b"0 8A5")
    scan = parse_scan(payload)
    assert scan.ranges[0] == 0.0 and scan.ranges[1] == pytest.approx(2.213)


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (SICK_EXAMPLE[:-40], "values"),  # the telegram ends inside the values
        (SICK_EXAMPLE.replace(b"8A1 8A5", b"8A1 8Z5"), "DIST1 values"),
        (SICK_EXAMPLE.replace(b"DIST1 3F800000", b"DIST1 3F8X0000"), "DIST1 scale factor"),
        (SICK_EXAMPLE.replace(b" 1388 15 ", b" 1388 FFFF "), "DIST1 values"),
        (SICK_EXAMPLE + b" 0", "end of telegram"),
        (SICK_EXAMPLE.replace(b"343 347", b"343  347"), "scan counter"),
        (b"sRA LMPscancfg 1388 1 1388 FFF92230 225510", "command"),
        (SICK_EXAMPLE.replace(b" 1388 168 0 1 DIST1", b" 1388 168 0 1 RSSI1"), "DIST1"),
    ],
)
def test_a_malformed_telegram_raises_an_error_naming_the_field(payload: bytes, field: str) -> None:
    with pytest.raises(TelegramError) as info:
        parse_scan(payload)
    assert field in info.value.field


# ---------------------------------------------------------------------------------------------------
# Property tests: nothing but the documented error, whatever the bytes


def _parse_or_documented_error(payload: bytes) -> None:
    with contextlib.suppress(TelegramError):
        parse_scan(payload)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_arbitrary_bytes_raise_only_telegram_error(data: bytes) -> None:
    _parse_or_documented_error(data)
    _parse_or_documented_error(b"sSN LMDscandata " + data)
    with contextlib.suppress(TelegramError):
        cola_a.parse_telegram(data)


@st.composite
def mutated(draw: st.DrawFn) -> bytes:
    real = [SICK_EXAMPLE, sick_data.mrs1000_payload(), *sick_data.derived_payloads()]  # read when drawn
    data = bytearray(draw(st.sampled_from(real)))
    for _ in range(draw(st.integers(1, 4))):
        pos = draw(st.integers(0, len(data) - 1))
        op = draw(st.sampled_from(["flip", "delete", "insert", "truncate", "space"]))
        if op == "flip":
            data[pos] = draw(st.integers(0, 255))
        elif op == "delete":
            del data[pos : pos + draw(st.integers(1, 8))]
        elif op == "insert":
            data[pos:pos] = draw(st.binary(min_size=1, max_size=8))
        elif op == "space":
            data[pos:pos] = b" "
        else:
            del data[pos:]
        if not data:
            data = bytearray(b"s")
    return bytes(data)


@sick_data.recorded
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_real_telegrams_raise_only_telegram_error(payload: bytes) -> None:
    _parse_or_documented_error(payload)
    framer = Framer()
    framer.feed(frame(payload) if 2 not in payload and 3 not in payload else payload)
