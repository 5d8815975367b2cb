# @package _global_
# Shorthand for sim=demo (wbtm-simulate preset=demo out=DIR).
defaults:
  - override /sim: demo
