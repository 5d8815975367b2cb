# wbtm-simulate: write a Watch-n-Patch-style dataset. preset=small|bench|paper (or sim=...), out=DIR.
defaults:
  - simulate_schema
  - sim: small
  - optional preset: null
  - _self_
out: ""
hydra:
  job:
    name: simulate
