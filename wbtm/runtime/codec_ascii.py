"""The wbtm pan/tilt ASCII protocol (``docs/protocol.md``): encode and decode, pure functions.

One command per line from the host, one reply line per command from the device, and a ready
banner after every reset. Angles travel as integer centidegrees. Decoders return
``(message or None, bytes consumed)``: ``None`` means "need more bytes"; malformed input raises
:class:`ProtocolError` whose ``consumed`` tells the caller how many bytes to drop.

This module must not import ``serial``, touch a port or keep state.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from wbtm.runtime.errors import ProtocolError

__all__ = [
    "MAX_LINE", "VERSION", "ANGLE_LIMIT_CDEG",
    "ERR_UNKNOWN", "ERR_ARGUMENT", "ERR_RANGE", "ERR_OVERLONG",
    "Move", "QueryPosition", "SetLaser", "Ping", "Command",
    "Ok", "Position", "Error", "Ready", "Reply",
    "encode_command", "decode_command", "encode_reply", "decode_reply",
    "deg_to_cdeg", "cdeg_to_deg",
]

MAX_LINE = 32
"""Longest line including the terminating ``\\n``; longer input is an error."""
VERSION = 1
ANGLE_LIMIT_CDEG = 18000
"""Angles on the wire are within +-180.00 degrees."""

ERR_UNKNOWN, ERR_ARGUMENT, ERR_RANGE, ERR_OVERLONG = 1, 2, 3, 4


@dataclass(frozen=True)
class Move:
    """``M <pan> <tilt>``: move both axes to these angles (centidegrees)."""

    pan_cdeg: int
    tilt_cdeg: int


@dataclass(frozen=True)
class QueryPosition:
    """``P``: report the current position, laser and motion state."""


@dataclass(frozen=True)
class SetLaser:
    """``L 1`` / ``L 0``: laser on or off."""

    on: bool


@dataclass(frozen=True)
class Ping:
    """``H``: heartbeat; feeds the device's laser watchdog."""


Command = Move | QueryPosition | SetLaser | Ping


@dataclass(frozen=True)
class Ok:
    """``OK``: the command was executed."""


@dataclass(frozen=True)
class Position:
    """``P <pan> <tilt> <laser> <moving>``: reply to :class:`QueryPosition`."""

    pan_cdeg: int
    tilt_cdeg: int
    laser: bool
    moving: bool


@dataclass(frozen=True)
class Error:
    """``ERR <code> <word>``: the command was refused (code 1-4, see module constants)."""

    code: int
    text: str


@dataclass(frozen=True)
class Ready:
    """``READY WBPT <version>``: the banner sent after reset."""

    version: int


Reply = Ok | Position | Error | Ready

_INT = r"(-?(?:0|[1-9][0-9]{0,4}))"
_MOVE = re.compile(rb"M " + _INT.encode() + rb" " + _INT.encode())
_POS = re.compile(rb"P " + _INT.encode() + rb" " + _INT.encode() + rb" ([01]) ([01])")
_ERR = re.compile(rb"ERR ([1-9]) ([a-z_]{1,16})")
_READY = re.compile(rb"READY WBPT ([1-9][0-9]{0,3})")
_WORD = re.compile(r"[a-z_]{1,16}")


def deg_to_cdeg(deg: float) -> int:
    """Degrees -> integer centidegrees on the wire (rounded to nearest)."""
    return int(round(float(deg) * 100.0))


def cdeg_to_deg(cdeg: int) -> float:
    return cdeg / 100.0


def _check_angle(name: str, v: int) -> None:
    if not isinstance(v, int) or isinstance(v, bool) or abs(v) > ANGLE_LIMIT_CDEG:
        raise ValueError(f"{name}: expected an int within +-{ANGLE_LIMIT_CDEG} centidegrees, "
                         f"found {v!r}")


def encode_command(cmd: Command) -> bytes:
    """A command -> its line, e.g. ``Move(1500, -250)`` -> ``b"M 1500 -250\\n"``."""
    if isinstance(cmd, Move):
        _check_angle("pan_cdeg", cmd.pan_cdeg)
        _check_angle("tilt_cdeg", cmd.tilt_cdeg)
        return b"M %d %d\n" % (cmd.pan_cdeg, cmd.tilt_cdeg)
    if isinstance(cmd, QueryPosition):
        return b"P\n"
    if isinstance(cmd, SetLaser):
        return b"L 1\n" if cmd.on else b"L 0\n"
    if isinstance(cmd, Ping):
        return b"H\n"
    raise TypeError(f"encode_command: expected a Command, found {type(cmd).__name__}")


def encode_reply(reply: Reply) -> bytes:
    """A reply -> its line (the device side; used by the simulator and the tests)."""
    if isinstance(reply, Ok):
        return b"OK\n"
    if isinstance(reply, Position):
        _check_angle("pan_cdeg", reply.pan_cdeg)
        _check_angle("tilt_cdeg", reply.tilt_cdeg)
        return b"P %d %d %d %d\n" % (reply.pan_cdeg, reply.tilt_cdeg, int(bool(reply.laser)),
                                      int(bool(reply.moving)))
    if isinstance(reply, Error):
        if not 1 <= reply.code <= 9 or not _WORD.fullmatch(reply.text):
            raise ValueError(f"Error reply: expected code 1-9 and a lower-case word, found "
                             f"{reply.code!r} {reply.text!r}")
        return b"ERR %d %s\n" % (reply.code, reply.text.encode())
    if isinstance(reply, Ready):
        if not 1 <= reply.version <= 9999:
            raise ValueError(f"Ready banner: version must be 1-9999, found {reply.version!r}")
        return b"READY WBPT %d\n" % reply.version
    raise TypeError(f"encode_reply: expected a Reply, found {type(reply).__name__}")


def _split_line(buf: bytes) -> tuple[bytes | None, int]:
    """The first line of ``buf`` without terminator(s), and the bytes it takes."""
    end = buf.find(b"\n", 0, MAX_LINE)
    if end < 0:
        if len(buf) >= MAX_LINE:
            raise ProtocolError(f"no line end within {MAX_LINE} bytes: {bytes(buf[:MAX_LINE])!r}",
                                consumed=MAX_LINE)
        return None, 0
    line = bytes(buf[:end])
    if line.endswith(b"\r"):
        line = line[:-1]
    return line, end + 1


def _angle(raw: bytes, consumed: int, line: bytes) -> int:
    v = int(raw)
    if abs(v) > ANGLE_LIMIT_CDEG:
        raise ProtocolError(f"angle out of range +-{ANGLE_LIMIT_CDEG} in {line!r}", consumed)
    return v


def decode_command(buf: bytes) -> tuple[Command | None, int]:
    """Bytes from the host -> ``(command or None, consumed)``; raises :class:`ProtocolError`."""
    line, n = _split_line(buf)
    if line is None:
        return None, 0
    if line == b"P":
        return QueryPosition(), n
    if line == b"H":
        return Ping(), n
    if line == b"L 1":
        return SetLaser(True), n
    if line == b"L 0":
        return SetLaser(False), n
    m = _MOVE.fullmatch(line)
    if m:
        return Move(_angle(m[1], n, line), _angle(m[2], n, line)), n
    raise ProtocolError(f"not a command: {line!r}", consumed=n)


def decode_reply(buf: bytes) -> tuple[Reply | None, int]:
    """Bytes from the device -> ``(reply or None, consumed)``; raises :class:`ProtocolError`."""
    line, n = _split_line(buf)
    if line is None:
        return None, 0
    if line == b"OK":
        return Ok(), n
    m = _POS.fullmatch(line)
    if m:
        return Position(_angle(m[1], n, line), _angle(m[2], n, line), m[3] == b"1",
                        m[4] == b"1"), n
    m = _ERR.fullmatch(line)
    if m:
        return Error(int(m[1]), m[2].decode()), n
    m = _READY.fullmatch(line)
    if m:
        return Ready(int(m[1])), n
    raise ProtocolError(f"not a reply: {line!r}", consumed=n)
