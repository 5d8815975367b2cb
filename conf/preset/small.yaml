# @package _global_
# Shorthand for sim=small (wbtm-simulate preset=small out=DIR).
defaults:
  - override /sim: small
