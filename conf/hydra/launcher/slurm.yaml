# @package hydra.launcher
# Sweep jobs on a SLURM cluster through submitit (hydra-submitit-launcher, the `launchers` extra).
# The same command as on one machine, with this launcher, run from a login node:
#   wbtm-eval -m experiment=sweep_k hydra/launcher=slurm \
#       hydra.launcher.partition=<your partition> hydra.launcher.timeout_min=240 \
#       hydra.launcher.cpus_per_task=4 hydra.launcher.mem_gb=16 [hydra.launcher.account=<acct>]
# Set the keys below for your site (ask `sinfo -s` for partitions and their time limits), or copy
# this file into your own config dir (hydra.searchpath) with them filled in. A CUDA job also
# needs hydra.launcher.gpus_per_node=1 and train.device=cuda (and models.hmm.device=cuda).
# The whole sweep is one job array; array_parallelism caps how many run at once. The jobs run
# this Python (the same venv) on the compute nodes: the venv, data.root and cache_dir must be
# on a filesystem they see (simulate once first, or pass data.root; see experiment/sweep_k).
# Logs and pickles: <sweep dir>/.submitit/<array job id>/. Every key of the plugin's
# SlurmQueueConf (qos, constraint, exclude, gres, setup, additional_parameters, ...) can be set
# as hydra.launcher.<key>.
defaults:
  - submitit_slurm
  - _self_
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
partition: null        # SLURM --partition (null: the cluster's default partition)
account: null          # SLURM --account, where the site requires one
qos: null              # SLURM --qos
timeout_min: 240       # --time in minutes: one wbtm-eval job (4 methods x its seeds x scenes)
cpus_per_task: 4       # --cpus-per-task: torch threads and feature-extraction workers
gpus_per_node: null    # --gpus-per-node (null: none asked for); 1 with train.device=cuda
tasks_per_node: 1      # one Python process per job
mem_gb: 16             # --mem in GB: the features of a paper-sized scene fit in 16
nodes: 1
name: ${hydra.job.name}
array_parallelism: 64  # at most this many jobs of the array at once
max_num_timeout: 0     # resubmissions of a job preempted or timed out
signal_delay_s: 120
setup: []              # shell lines run before each job, e.g. ["module load python/3.11"]
