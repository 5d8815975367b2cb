# wbtm-train: fit model=wbtm|catm|lda|hmm per scene; logs and checkpoints in the run directory.
# Corpus source: corpus=DIR, else data.root=DIR, else a corpus drawn from the model (generate.*).
# Resume after an interruption: run again with hydra.run.dir=<the interrupted run's directory>.
defaults:
  - train_schema
  - train_app       # job name, --help, logging (wbtm/cli/_app.py)
  - data: default
  - features: default
  - model: wbtm
  - train: default
  - detect: default  # the detection calibration stored beside model.pt (calibration.json)
  - _self_
corpus: ""
cache_dir: ""
resume: true
