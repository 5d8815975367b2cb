# Short run for tests and the demo. Schema: wbtm.models.spec.TrainSpec.
n_sweeps: 20
burn_in: 10
init_lda_sweeps: 3
checkpoint_every: 5
infer_sweeps: 10
infer_burn_in: 5
seed: 0
n_chains: 1
device: cpu
log_every: 5
