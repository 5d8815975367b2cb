# Gibbs sampling run. Schema: wbtm.models.spec.TrainSpec.
n_sweeps: 200
burn_in: 100
init_lda_sweeps: 3
checkpoint_every: 10
infer_sweeps: 60
infer_burn_in: 20
seed: 0
n_chains: 4       # chains run; the one with the highest post-burn-in loglik/joint is kept (docs/design.md)
device: cpu
log_every: 10
