# @package hydra.launcher
# Parallel sweep jobs on this machine (hydra-joblib-launcher, the `launchers` extra):
#   wbtm-eval -m experiment=sweep_k hydra/launcher=joblib_local hydra.launcher.n_jobs=4
# Each job is a loky worker process; joblib caps the BLAS/OpenMP (and so torch) threads of every
# worker at (cores // n_jobs), so n_jobs x threads never oversubscribes the machine.
# Every key of the plugin's JobLibLauncherConf can be overridden as hydra.launcher.<key>.
defaults:
  - joblib
  - _self_
n_jobs: 2              # parallel jobs (-1: one per core)
backend: loky          # separate processes: the jobs share no torch state
prefer: processes
verbose: 0
timeout: null          # seconds per job (null: none)
batch_size: 1          # one job per dispatch: the jobs are long and of uneven length
