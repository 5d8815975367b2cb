# wbtm-features: per-scene corpora (words, timestamps, boxes, frame features) from a dataset.
defaults:
  - features_schema
  - features_app       # job name, --help, logging (wbtm/cli/_app.py)
  - data: default
  - features: default
  - _self_
cache_dir: ""
