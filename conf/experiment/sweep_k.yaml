# @package _global_
# The paper's parameter study as one Hydra multirun: every method's number of action-topics
# (n_action_topics, Figs. 6-7), WBTM's temporal weight (models.wbtm.temporal_weight) and the
# seed, one seed per job so that a cluster runs them in parallel (4 x 3 x 3 = 36 jobs). Each job
# is a full wbtm-eval run (results.json, table.md, ... in <sweep dir>/<job number>/).
#
#   wbtm-eval -m experiment=sweep_k                                   # one job after another
#   wbtm-eval -m experiment=sweep_k hydra/launcher=joblib_local hydra.launcher.n_jobs=4
#   wbtm-eval -m experiment=sweep_k hydra/launcher=slurm hydra.launcher.partition=<p>
#   wbtm-eval -m experiment=sweep_k n_action_topics=10,20 train=quick   # a smaller grid
#   wbtm-eval -m experiment=sweep_k n_object_topics=10,20                # P too: 72 jobs
#   python scripts/collect_sweep.py multirun/sweep_k/<timestamp>   # one table, seeds pooled
#
# A value given on the command line replaces that parameter's list here; a new swept key
# (n_object_topics, models.<method>.<key>, data.root=A,B) adds a dimension to the grid.
# The temporal weight changes only WBTM: the baselines are refitted identically for each
# weight (same seed, same results), which costs time but keeps every job a complete,
# comparable table; add eval.methods=[wbtm] to sweep WBTM alone. Seeds go through eval.seeds
# (the protocol gives each method the run's seed; train.seed is overridden by it).
#
# Data: data.root=DIR for a dataset; without it every job simulates the `sim` preset into the
# shared cache (cache_dir), so run one job first (e.g. `wbtm-eval experiment=demo`) or simulate
# once with wbtm-simulate and pass data.root, to keep parallel jobs from simulating at once.
hydra:
  sweep:
    dir: multirun/sweep_k/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      n_action_topics: 10,15,20,25
      models.wbtm.temporal_weight: 0.3,1.0,3.0
      eval.seeds: "[0],[1],[2]"
