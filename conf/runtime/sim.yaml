# The whole rig simulated: ptsim:// speaks the wbtm ASCII protocol (protocol: maestro for the
# Maestro variant) and the pan/tilt camera is the simulator's view.
defaults:
  - default
  - _self_
serial_url: ptsim://default
device:
  ready_timeout_s: 1.0
safety:
  require_fresh_bodies: false
pointing:
  settle_s: 0.0
