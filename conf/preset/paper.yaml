# @package _global_
# Shorthand for sim=paper (wbtm-simulate preset=paper out=DIR, as the simulator issue asks).
defaults:
  - override /sim: paper
