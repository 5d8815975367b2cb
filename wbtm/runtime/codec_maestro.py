"""Pololu Maestro compact protocol: encode and decode, pure functions.

Commands (host -> Maestro), data bytes are 7-bit:

=================  ==========================================  ===================
Set Target         ``0x84, channel, target & 0x7F, target >> 7 & 0x7F``   no reply
Set Speed          ``0x87, channel, speed low 7, speed high 7``           no reply
Set Acceleration   ``0x89, channel, accel low 7, accel high 7``           no reply
Get Position       ``0x90, channel``                       2 bytes, little-endian
Get Moving State   ``0x93``                                1 byte (0 or 1)
Get Errors         ``0xA1``                                2 bytes, little-endian
=================  ==========================================  ===================

Targets are in quarter-microseconds (1500 us -> 6000). A channel configured as a digital output
is high for targets >= 6000 (1500 us) and low below: that drives the laser.

Decoders return ``(value or None, bytes consumed)``; malformed input raises
:class:`ProtocolError` with ``consumed``. This module must not import ``serial`` or keep state.
"""

from __future__ import annotations

from dataclasses import dataclass

from wbtm.runtime.errors import ProtocolError

__all__ = [
    "SET_TARGET", "SET_SPEED", "SET_ACCELERATION", "GET_POSITION", "GET_MOVING_STATE",
    "GET_ERRORS", "MAX_CHANNEL", "MAX_TARGET", "OUTPUT_HIGH", "OUTPUT_LOW",
    "SetTarget", "SetSpeed", "SetAcceleration", "GetPosition", "GetMovingState", "GetErrors",
    "MaestroCommand", "encode_command", "decode_command", "reply_length",
    "encode_u16", "decode_u16", "encode_u8", "decode_u8",
    "encode_set_target", "encode_get_position", "encode_get_errors",
    "angle_to_target", "target_to_angle",
]

SET_TARGET, SET_SPEED, SET_ACCELERATION = 0x84, 0x87, 0x89
GET_POSITION, GET_MOVING_STATE, GET_ERRORS = 0x90, 0x93, 0xA1
MAX_CHANNEL = 23
MAX_TARGET = 0x3FFF
OUTPUT_HIGH = 8000  # 2000 us: well above the 1500 us output threshold
OUTPUT_LOW = 4000  # 1000 us


@dataclass(frozen=True)
class SetTarget:
    channel: int
    target: int


@dataclass(frozen=True)
class SetSpeed:
    channel: int
    speed: int


@dataclass(frozen=True)
class SetAcceleration:
    channel: int
    acceleration: int


@dataclass(frozen=True)
class GetPosition:
    channel: int


@dataclass(frozen=True)
class GetMovingState:
    pass


@dataclass(frozen=True)
class GetErrors:
    pass


MaestroCommand = SetTarget | SetSpeed | SetAcceleration | GetPosition | GetMovingState | GetErrors

_WITH_VALUE = {SET_TARGET: SetTarget, SET_SPEED: SetSpeed, SET_ACCELERATION: SetAcceleration}
_LENGTH = {SET_TARGET: 4, SET_SPEED: 4, SET_ACCELERATION: 4, GET_POSITION: 2,
           GET_MOVING_STATE: 1, GET_ERRORS: 1}


def _check(name: str, v: int, hi: int) -> None:
    if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= hi:
        raise ValueError(f"{name}: expected an int in 0..{hi}, found {v!r}")


def encode_command(cmd: MaestroCommand) -> bytes:
    """A command -> its bytes, e.g. ``SetTarget(0, 6000)`` -> ``84 00 70 2E``."""
    if isinstance(cmd, SetTarget | SetSpeed | SetAcceleration):
        value = cmd.target if isinstance(cmd, SetTarget) else (
            cmd.speed if isinstance(cmd, SetSpeed) else cmd.acceleration)
        _check("channel", cmd.channel, MAX_CHANNEL)
        _check(type(cmd).__name__ + " value", value, MAX_TARGET)
        op = {SetTarget: SET_TARGET, SetSpeed: SET_SPEED, SetAcceleration: SET_ACCELERATION}[
            type(cmd)]
        return bytes((op, cmd.channel, value & 0x7F, (value >> 7) & 0x7F))
    if isinstance(cmd, GetPosition):
        _check("channel", cmd.channel, MAX_CHANNEL)
        return bytes((GET_POSITION, cmd.channel))
    if isinstance(cmd, GetMovingState):
        return bytes((GET_MOVING_STATE,))
    if isinstance(cmd, GetErrors):
        return bytes((GET_ERRORS,))
    raise TypeError(f"encode_command: expected a Maestro command, found {type(cmd).__name__}")


def encode_set_target(channel: int, target: int) -> bytes:
    return encode_command(SetTarget(channel, target))


def encode_get_position(channel: int) -> bytes:
    return encode_command(GetPosition(channel))


def encode_get_errors() -> bytes:
    return encode_command(GetErrors())


def reply_length(cmd: MaestroCommand) -> int:
    """How many bytes the Maestro answers to ``cmd`` (0 for commands without a reply)."""
    if isinstance(cmd, GetPosition | GetErrors):
        return 2
    if isinstance(cmd, GetMovingState):
        return 1
    return 0


def decode_command(buf: bytes) -> tuple[MaestroCommand | None, int]:
    """Bytes from the host -> ``(command or None, consumed)`` (the device side).

    A data byte (< 0x80) where a command byte is expected, an unknown command byte, or a byte
    >= 0x80 inside a command's data raise :class:`ProtocolError`; ``consumed`` then skips up to
    (not including) the next byte that could start a command.
    """
    if not buf:
        return None, 0
    op = buf[0]
    if op < 0x80:
        raise ProtocolError(f"data byte 0x{op:02X} where a command byte was expected", 1)
    if op not in _LENGTH:
        raise ProtocolError(f"unknown Maestro command byte 0x{op:02X}", 1)
    n = _LENGTH[op]
    for i in range(1, min(n, len(buf))):
        if buf[i] >= 0x80:
            raise ProtocolError(f"byte 0x{buf[i]:02X} >= 0x80 inside command 0x{op:02X}", i)
    if len(buf) < n:
        return None, 0
    if op in _WITH_VALUE:
        if buf[1] > MAX_CHANNEL:
            raise ProtocolError(f"channel {buf[1]} > {MAX_CHANNEL} in command 0x{op:02X}", n)
        return _WITH_VALUE[op](buf[1], buf[2] | (buf[3] << 7)), n
    if op == GET_POSITION:
        if buf[1] > MAX_CHANNEL:
            raise ProtocolError(f"channel {buf[1]} > {MAX_CHANNEL} in Get Position", n)
        return GetPosition(buf[1]), n
    if op == GET_MOVING_STATE:
        return GetMovingState(), 1
    return GetErrors(), 1


def encode_u16(value: int) -> bytes:
    """A 2-byte little-endian reply (Get Position, Get Errors)."""
    _check("u16 reply", value, 0xFFFF)
    return bytes((value & 0xFF, value >> 8))


def decode_u16(buf: bytes) -> tuple[int | None, int]:
    """A 2-byte little-endian reply -> ``(value or None, consumed)``."""
    if len(buf) < 2:
        return None, 0
    return buf[0] | (buf[1] << 8), 2


def encode_u8(value: int) -> bytes:
    _check("u8 reply", value, 0xFF)
    return bytes((value,))


def decode_u8(buf: bytes) -> tuple[int | None, int]:
    """A 1-byte reply (Get Moving State: 0 or 1) -> ``(value or None, consumed)``."""
    if not buf:
        return None, 0
    if buf[0] > 1:
        raise ProtocolError(f"moving state must be 0 or 1, found {buf[0]}", 1)
    return buf[0], 1


def angle_to_target(deg: float, center_us: float, us_per_deg: float) -> int:
    """Servo angle -> Maestro target in quarter-microseconds (clipped to 0..16383)."""
    q = int(round((center_us + deg * us_per_deg) * 4.0))
    return min(max(q, 0), MAX_TARGET)


def target_to_angle(target: int, center_us: float, us_per_deg: float) -> float:
    return (target / 4.0 - center_us) / us_per_deg
