"""The runtime's exceptions: protocol, device, safety and pointing failures.

Pure definitions; this module must not import ``serial`` or touch any device.
"""

from __future__ import annotations

__all__ = ["ProtocolError", "DeviceError", "DeviceTimeout", "SafetyError", "InterlockError",
           "Terminated"]


class ProtocolError(ValueError):
    """Bytes that do not form a valid message of the protocol.

    ``consumed`` is how many bytes of the buffer the decoder has used up (the caller drops them
    and decodes the rest), so a decoder can resynchronise on garbage.
    """

    def __init__(self, message: str, consumed: int) -> None:
        super().__init__(message)
        self.consumed = int(consumed)


class DeviceError(RuntimeError):
    """The pan/tilt device failed: an error reply, repeated garbage, a vanished port.

    Raised after bounded retries; the message names the port, the request and what came back.
    """


class DeviceTimeout(DeviceError):
    """No complete reply before the deadline (after bounded retries)."""


class SafetyError(RuntimeError):
    """A request the safety layer refuses (outside the angle limits with ``clamp=False``...)."""


class InterlockError(SafetyError):
    """The eye-safety interlock refused: the beam would pass too close to a tracked head."""


class Terminated(BaseException):
    """Raised from the SIGTERM handler so that every ``finally`` (laser off) runs.

    A ``BaseException`` like ``KeyboardInterrupt``: ``except Exception`` does not swallow it.
    """
