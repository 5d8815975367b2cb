# @package _global_
# Shorthand for sim=bench (wbtm-simulate preset=bench out=DIR).
defaults:
  - override /sim: bench
