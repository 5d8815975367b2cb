# @package _global_
# The README's demo (make demo): the `demo` simulated preset (both scenes at the bench pace, 38
# videos), one seed, features in two processes. First run: simulate + extract (cached under
# cache_dir), then train and evaluate all four methods; detection pictures are listed as written.
defaults:
  - override /sim: demo
features:
  n_jobs: 2
eval:
  seeds: [0]
