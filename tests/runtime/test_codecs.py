"""Codecs byte for byte (hand-written bytes) and Hypothesis round trips / garbage."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wbtm.runtime import codec_ascii as ca
from wbtm.runtime import codec_maestro as cm
from wbtm.runtime.errors import ProtocolError

# ---- ASCII: hand-written bytes --------------------------------------------------------------


@pytest.mark.parametrize("cmd, wire", [
    (ca.Move(1500, -250), b"M 1500 -250\n"),
    (ca.Move(0, 0), b"M 0 0\n"),
    (ca.Move(-18000, 18000), b"M -18000 18000\n"),
    (ca.QueryPosition(), b"P\n"),
    (ca.SetLaser(True), b"L 1\n"),
    (ca.SetLaser(False), b"L 0\n"),
    (ca.Ping(), b"H\n"),
])
def test_ascii_command_bytes(cmd, wire):
    assert ca.encode_command(cmd) == wire
    assert ca.decode_command(wire) == (cmd, len(wire))


@pytest.mark.parametrize("reply, wire", [
    (ca.Ok(), b"OK\n"),
    (ca.Position(1234, -56, True, False), b"P 1234 -56 1 0\n"),
    (ca.Position(0, 0, False, True), b"P 0 0 0 1\n"),
    (ca.Error(3, "range"), b"ERR 3 range\n"),
    (ca.Ready(1), b"READY WBPT 1\n"),
])
def test_ascii_reply_bytes(reply, wire):
    assert ca.encode_reply(reply) == wire
    assert ca.decode_reply(wire) == (reply, len(wire))


def test_ascii_crlf_and_partial_and_concatenated():
    assert ca.decode_reply(b"OK\r\nP 1 2 0 0\n") == (ca.Ok(), 4)
    assert ca.decode_reply(b"P 1 2") == (None, 0)
    assert ca.decode_reply(b"") == (None, 0)
    buf = b"OK\nERR 1 unknown\n"
    r1, n1 = ca.decode_reply(buf)
    r2, n2 = ca.decode_reply(buf[n1:])
    assert (r1, r2, n1 + n2) == (ca.Ok(), ca.Error(1, "unknown"), len(buf))


@pytest.mark.parametrize("wire", [b"X\n", b"M 1\n", b"M 1 2 3\n", b"M 18001 0\n", b"L 2\n",
                                  b"M 01 2\n", b"m 1 2\n", b"\xff\n", b"\n"])
def test_ascii_bad_commands_raise_and_consume_the_line(wire):
    with pytest.raises(ProtocolError) as e:
        ca.decode_command(wire + b"P\n")
    assert e.value.consumed == len(wire)


def test_ascii_overlong_line():
    with pytest.raises(ProtocolError) as e:
        ca.decode_reply(b"A" * 40)
    assert e.value.consumed == ca.MAX_LINE
    assert ca.decode_reply(b"A" * (ca.MAX_LINE - 1)) == (None, 0)


def test_ascii_encode_validates():
    with pytest.raises(ValueError, match="pan_cdeg"):
        ca.encode_command(ca.Move(18001, 0))
    with pytest.raises(ValueError):
        ca.encode_reply(ca.Error(3, "Bad Word"))
    assert ca.deg_to_cdeg(12.345) == 1234 or ca.deg_to_cdeg(12.345) == 1235
    assert ca.deg_to_cdeg(-0.5) == -50


angles = st.integers(-ca.ANGLE_LIMIT_CDEG, ca.ANGLE_LIMIT_CDEG)
commands = st.one_of(st.builds(ca.Move, angles, angles), st.just(ca.QueryPosition()),
                     st.builds(ca.SetLaser, st.booleans()), st.just(ca.Ping()))
replies = st.one_of(st.just(ca.Ok()),
                    st.builds(ca.Position, angles, angles, st.booleans(), st.booleans()),
                    st.builds(ca.Error, st.integers(1, 9),
                              st.from_regex(r"[a-z_]{1,16}", fullmatch=True)),
                    st.builds(ca.Ready, st.integers(1, 9999)))


@settings(max_examples=200, deadline=None)
@given(st.lists(commands, max_size=8))
def test_ascii_command_stream_round_trip(cmds):
    buf = b"".join(ca.encode_command(c) for c in cmds)
    out = []
    while buf:
        c, n = ca.decode_command(buf)
        assert c is not None
        out.append(c)
        buf = buf[n:]
    assert out == cmds


@settings(max_examples=200, deadline=None)
@given(replies)
def test_ascii_reply_round_trip(reply):
    wire = ca.encode_reply(reply)
    assert ca.decode_reply(wire + b"OK\n") == (reply, len(wire))


def _drain(decode, buf: bytes) -> int:
    """Decode until no progress; returns the number of messages; checks consumption rules."""
    n_msgs = 0
    while True:
        try:
            msg, n = decode(buf)
        except ProtocolError as e:
            assert 1 <= e.consumed <= len(buf)
            buf = buf[e.consumed:]
            continue
        if msg is None:
            assert n == 0
            return n_msgs
        assert 1 <= n <= len(buf)
        n_msgs += 1
        buf = buf[n:]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=120))
def test_ascii_decoders_on_garbage_only_raise_protocol_error(buf):
    _drain(ca.decode_reply, buf)
    _drain(ca.decode_command, buf)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=40), replies)
def test_ascii_resynchronises_after_garbage_line(junk, reply):
    junk = junk.replace(b"\n", b"")[: ca.MAX_LINE - 1] + b"\n"
    buf = junk + ca.encode_reply(reply)
    seen = []
    while buf:
        try:
            msg, n = ca.decode_reply(buf)
        except ProtocolError as e:
            buf = buf[e.consumed:]
            continue
        if msg is None:
            break
        seen.append(msg)
        buf = buf[n:]
    assert seen[-1] == reply


# ---- Maestro: hand-written bytes ------------------------------------------------------------


def test_maestro_set_target_1500us_channel0():
    # 1500 us = 6000 quarter-us = 0x1770 -> low 7 bits 0x70, high 7 bits 0x2E
    assert cm.encode_set_target(0, 6000) == bytes([0x84, 0x00, 0x70, 0x2E])
    assert cm.angle_to_target(0.0, 1500.0, 10.0) == 6000


@pytest.mark.parametrize("cmd, wire", [
    (cm.SetTarget(5, 8000), bytes([0x84, 0x05, 0x40, 0x3E])),   # 2000 us
    (cm.SetTarget(23, 0), bytes([0x84, 0x17, 0x00, 0x00])),
    (cm.SetTarget(1, 16383), bytes([0x84, 0x01, 0x7F, 0x7F])),
    (cm.SetSpeed(2, 140), bytes([0x87, 0x02, 0x0C, 0x01])),
    (cm.SetAcceleration(3, 4), bytes([0x89, 0x03, 0x04, 0x00])),
    (cm.GetPosition(2), bytes([0x90, 0x02])),
    (cm.GetMovingState(), bytes([0x93])),
    (cm.GetErrors(), bytes([0xA1])),
])
def test_maestro_command_bytes(cmd, wire):
    assert cm.encode_command(cmd) == wire
    assert cm.decode_command(wire) == (cmd, len(wire))


def test_maestro_replies():
    assert cm.decode_u16(bytes([0x70, 0x17])) == (6000, 2)
    assert cm.encode_u16(6000) == bytes([0x70, 0x17])
    assert cm.decode_u16(bytes([0x70])) == (None, 0)
    assert cm.decode_u8(bytes([1])) == (1, 1)
    with pytest.raises(ProtocolError):
        cm.decode_u8(bytes([7]))
    assert cm.reply_length(cm.GetPosition(0)) == 2
    assert cm.reply_length(cm.SetTarget(0, 0)) == 0


def test_maestro_bad_bytes():
    with pytest.raises(ProtocolError) as e:
        cm.decode_command(bytes([0x05, 0x84]))
    assert e.value.consumed == 1
    with pytest.raises(ProtocolError) as e:
        cm.decode_command(bytes([0xFF]))
    assert e.value.consumed == 1
    with pytest.raises(ProtocolError) as e:   # a new command byte inside Set Target's data
        cm.decode_command(bytes([0x84, 0x00, 0x90, 0x01]))
    assert e.value.consumed == 2
    assert cm.decode_command(bytes([0x84, 0x00, 0x70])) == (None, 0)
    with pytest.raises(ValueError, match="channel"):
        cm.encode_set_target(24, 6000)
    with pytest.raises(ValueError):
        cm.encode_set_target(0, 16384)


maestro_cmds = st.one_of(
    st.builds(cm.SetTarget, st.integers(0, 23), st.integers(0, cm.MAX_TARGET)),
    st.builds(cm.SetSpeed, st.integers(0, 23), st.integers(0, cm.MAX_TARGET)),
    st.builds(cm.SetAcceleration, st.integers(0, 23), st.integers(0, cm.MAX_TARGET)),
    st.builds(cm.GetPosition, st.integers(0, 23)), st.just(cm.GetMovingState()),
    st.just(cm.GetErrors()))


@settings(max_examples=200, deadline=None)
@given(st.lists(maestro_cmds, max_size=10))
def test_maestro_stream_round_trip(cmds):
    buf = b"".join(cm.encode_command(c) for c in cmds)
    out = []
    while buf:
        c, n = cm.decode_command(buf)
        out.append(c)
        buf = buf[n:]
    assert out == cmds


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 0xFFFF))
def test_maestro_u16_round_trip(v):
    assert cm.decode_u16(cm.encode_u16(v) + b"\x00") == (v, 2)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=60))
def test_maestro_decoder_on_garbage_only_raises_protocol_error(buf):
    _drain(cm.decode_command, buf)
    _drain(cm.decode_u8, buf)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=20), maestro_cmds)
def test_maestro_resynchronises_on_next_command(junk, cmd):
    buf = junk + cm.encode_command(cmd)
    seen = []
    while buf:
        try:
            c, n = cm.decode_command(buf)
        except ProtocolError as e:
            buf = buf[e.consumed:]
            continue
        if c is None:
            break
        seen.append(c)
        buf = buf[n:]
    assert seen and seen[-1] == cmd
