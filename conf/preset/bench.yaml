# @package _global_
# Shorthand for sim=bench (wbtm-simulate preset=bench out=DIR, as the simulator issue asks).
defaults:
  - override /sim: bench
