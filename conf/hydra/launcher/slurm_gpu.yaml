# Hydra's submitit_slurm launcher set up for warp_dvm: one GPU per job, a job array of at
# most array_parallelism jobs at a time. Use with:
#   python -m warp_dvm -m +sweep=phase_diagram hydra/launcher=slurm_gpu hydra.launcher.partition=gpu
defaults:
  - submitit_slurm

gpus_per_node: 1
tasks_per_node: 1
nodes: 1
cpus_per_task: 8
mem_gb: 32
timeout_min: 240
array_parallelism: 32
setup:
  - export WARP_CACHE_PATH="$HOME/.cache/warp"
