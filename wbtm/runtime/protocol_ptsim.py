"""pyserial URL handler for ``ptsim://NAME?protocol=ascii|maestro&seed=N&watchdog_ms=M``.

Registered by ``wbtm.runtime.devices.register_ptsim`` (adds ``wbtm.runtime`` to
``serial.protocol_handler_packages``). The port talks to the :class:`~wbtm.runtime.sim.RigSim`
registered under NAME (``default`` when empty), creating one from the query if there is none.
Replies are produced synchronously on ``write``; a read that finds nothing waits out its timeout,
like a silent device. This module must not know about the drivers.
"""

from __future__ import annotations

import time
import urllib.parse

import serial

from wbtm.runtime.sim import SimDevice, SimSpec, get_rig

__all__ = ["Serial"]


class Serial(serial.SerialBase):
    """A serial port whose other end is a simulated pan/tilt rig."""

    def open(self) -> None:
        if self._port is None:
            raise serial.SerialException("Port must be configured before it can be used.")
        if self.is_open:
            raise serial.SerialException("Port is already open.")
        parts = urllib.parse.urlsplit(self._port)
        if parts.scheme != "ptsim":
            raise serial.SerialException(f"expected a ptsim:// URL, found {self._port!r}")
        q = {k: v[-1] for k, v in urllib.parse.parse_qs(parts.query).items()}
        known = {"protocol", "seed", "watchdog_ms"}
        if set(q) - known:
            raise serial.SerialException(f"{self._port}: unknown option(s) "
                                         f"{sorted(set(q) - known)}; known: {sorted(known)}")
        try:
            spec = SimSpec(seed=int(q.get("seed", 0)),
                           watchdog_ms=int(q.get("watchdog_ms", 1000)))
            name = parts.netloc or "default"
            self.rig = get_rig(name, spec)
            self.device = SimDevice(self.rig, q.get("protocol", "ascii"))
        except ValueError as e:
            raise serial.SerialException(f"{self._port}: {e}") from e
        self._rx = bytearray(self.device.banner())
        self.is_open = True

    def close(self) -> None:
        self.is_open = False

    def _reconfigure_port(self) -> None:
        pass

    @property
    def in_waiting(self) -> int:
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise serial.PortNotOpenError()
        if len(self._rx) < size and self._timeout:
            time.sleep(min(self._timeout, 1.0) if not self._rx else 0)
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise serial.PortNotOpenError()
        data = bytes(data)
        self._rx += self.device.feed(data)
        return len(data)

    def reset_input_buffer(self) -> None:
        self._rx.clear()

    def reset_output_buffer(self) -> None:
        pass
