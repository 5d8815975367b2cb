# @package hydra.launcher
# The SLURM launcher's settings, run as local submitit processes (hydra-submitit-launcher's
# `submitit_local`, the `launchers` extra): the same job pickles, logs and resource keys as
# hydra/launcher=slurm, without a cluster. Check a sweep with it before sending it to SLURM:
#   wbtm-eval -m experiment=sweep_k hydra/launcher=slurm_local train=quick
# (This file cannot be called submitit_local.yaml: that name is the plugin's own config, which
# `hydra/launcher=submitit_local` still selects, with the plugin's defaults.)
# Logs and pickles: <sweep dir>/.submitit/<job id>/.
defaults:
  - submitit_local
  - _self_
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 60        # a job still running after this is killed
cpus_per_task: 1       # torch threads of each job follow this
gpus_per_node: 0
tasks_per_node: 1
mem_gb: 4
nodes: 1
name: ${hydra.job.name}
