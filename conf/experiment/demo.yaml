# @package _global_
# The README's demo (make demo): the small simulated preset, one seed, features in two processes.
# First run: simulate + extract (cached under cache_dir), then train and evaluate all four methods.
defaults:
  - override /sim: small
features:
  n_jobs: 2
eval:
  seeds: [0]
