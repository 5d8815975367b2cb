"""The runtime's config schema (config group ``runtime``): one frozen dataclass of the parts.

Compose ``conf/runtime/<name>.yaml`` into ``OmegaConf.structured(RuntimeSpec)`` and convert with
``OmegaConf.to_object``. This module must not open devices.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from wbtm.runtime.devices import DeviceSpec
from wbtm.runtime.pointing import PointingSpec
from wbtm.runtime.safety import SafetySpec
from wbtm.runtime.sim import SimSpec
from wbtm.runtime.watch import WatchSpec

__all__ = ["RuntimeSpec"]


@dataclass(frozen=True)
class RuntimeSpec:
    """Everything ``wbtm-watch`` needs besides the frame source and the detector.

    ``serial_url`` / ``protocol``: the device (``ptsim://`` for the simulator, ``/dev/ttyACM0``,
    ``socket://host:port``; ``ascii`` or ``maestro``); they override ``device.serial_url`` /
    ``device.protocol`` when non-empty, so ``runtime.serial_url=ptsim://`` is the one switch
    between hardware and simulator. ``camera``: ``"auto"`` (the simulator's view with
    ``ptsim://``, else OpenCV camera 0), ``"sim"``, or an OpenCV index / device path / URL.
    """

    serial_url: str = ""
    protocol: str = ""
    camera: str = "auto"
    device: DeviceSpec = field(default_factory=DeviceSpec)
    safety: SafetySpec = field(default_factory=SafetySpec)
    pointing: PointingSpec = field(default_factory=PointingSpec)
    watch: WatchSpec = field(default_factory=WatchSpec)
    sim: SimSpec = field(default_factory=SimSpec)

    def device_spec(self) -> DeviceSpec:
        """``device`` with the top-level ``serial_url`` / ``protocol`` applied."""
        d = self.device
        if self.serial_url:
            d = replace(d, serial_url=self.serial_url)
        if self.protocol:
            d = replace(d, protocol=self.protocol)
        return d

    @property
    def simulated(self) -> bool:
        return self.device_spec().serial_url.startswith("ptsim://")

    def camera_source(self) -> str:
        """The resolved camera: ``"sim"`` or an OpenCV source."""
        if self.camera == "auto":
            return "sim" if self.simulated else "0"
        return self.camera

    def validate(self) -> RuntimeSpec:
        self.device_spec().validate()
        self.safety.validate()
        self.pointing.validate()
        self.watch.validate()
        if self.simulated != (self.camera_source() == "sim"):
            raise ValueError(f"runtime.camera={self.camera!r} with runtime.serial_url="
                             f"{self.device_spec().serial_url!r}: the simulated rig and its "
                             "camera go together (use camera: auto)")
        return self
