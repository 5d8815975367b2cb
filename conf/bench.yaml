# wbtm-bench: figures and same-run ratios of every suite (models, hmm, features, sim, runtime, eval).
defaults:
  - bench_schema
  - bench_app       # job name, --help, logging (wbtm/cli/_app.py)
  - _self_
suites: []
quick: false
threads: 0
