# @package _global_
# The README's demo: the small simulated preset, short sampler runs, one seed. Minutes on 2 cores.
defaults:
  - override /sim: small
  - override /train: quick
eval:
  seeds: [0]
