# wbtm-eval: the paper's protocol on data.root=DIR (or, with no root, on the simulated `sim`
# preset: `bench` by default, the benchmark of docs/results.md; experiment=demo uses the
# quicker `small`). Every method's model config comes from conf/model; n_action_topics=K sets all.
defaults:
  - eval_schema
  - eval_app       # job name, --help, logging (wbtm/cli/_app.py)
  - data: default
  - sim: bench
  - features: default
  - model@models.hmm: hmm
  - model@models.lda: lda
  - model@models.catm: catm
  - model@models.wbtm: wbtm
  - train: default
  - eval: default
  - detect: default
  - optional experiment: null
  - _self_
cache_dir: ""
n_action_topics: null
n_object_topics: null
