# wbtm-simulate: write a Watch-n-Patch-style dataset. preset=small|bench|paper (or sim=...), out=DIR.
defaults:
  - simulate_schema
  - simulate_app       # job name, --help, logging (wbtm/cli/_app.py)
  - sim: small
  - optional preset: null
  - _self_
out: ""
overwrite: false
