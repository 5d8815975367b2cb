"""The deployed Watch-Bot: frame sources, the watch loop, pan/tilt + laser devices, pointing,
safety and the rig simulator.

Modules (nothing is imported eagerly, so ``ptsim://`` and ``import wbtm.runtime`` stay cheap):

- ``codec_ascii``, ``codec_maestro``: pure byte codecs (``docs/protocol.md``; Pololu Maestro).
- ``devices``: the ``PanTilt`` protocol, ``AsciiPanTilt``, ``MaestroPanTilt``, ``open_pantilt``.
- ``safety``: ``SafePanTilt`` (limits, speed, on-time, eye-safety interlock), ``laser_guard``.
- ``pointing``: homography + laser-spot differencing + small steps, ``point_at``.
- ``sources``: ``Frame``, ``FrameSource``, ``ReplaySource``, ``make_source`` (Hydra plugin).
- ``watch``: ``Detector``, ``Reminder``, ``watch``, ``LaserPointer``.
- ``sim``, ``protocol_ptsim``, ``geometry``: the rig simulator and its ``ptsim://`` URL scheme.
- ``trial``: ``run_pointing_trial`` (robot experiment), ``open_runtime`` (for ``wbtm-watch``).
- ``spec``: ``RuntimeSpec``, the ``runtime`` config group's schema; ``bench``: ``benchmark``.

This package must not train models or read datasets other than through ``wbtm.data``.
"""
