# @package _global_
# Shorthand for sim=small (wbtm-simulate preset=small out=DIR, as the simulator issue asks).
defaults:
  - override /sim: small
