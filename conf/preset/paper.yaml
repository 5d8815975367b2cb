# @package _global_
# Shorthand for sim=paper (wbtm-simulate preset=paper out=DIR).
defaults:
  - override /sim: paper
