# wbtm-features: per-scene corpora (words, timestamps, boxes, frame features) from a dataset.
defaults:
  - features_schema
  - data: default
  - features: default
  - _self_
cache_dir: ""
hydra:
  job:
    name: features
