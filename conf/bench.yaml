# wbtm-bench: figures and same-run ratios of every suite (models, hmm, features, sim, runtime, eval).
defaults:
  - bench_schema
  - _self_
suites: []
quick: false
threads: 0
hydra:
  job:
    name: bench
