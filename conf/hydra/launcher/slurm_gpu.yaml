# Hydra's submitit_slurm launcher set up for warp_dvm: one GPU per job, a job array of at
# most array_parallelism jobs at a time. Use with:
#   python -m warp_dvm -m +sweep=phase_diagram hydra/launcher=slurm_gpu hydra.launcher.partition=gpu
# What each key does for a run that hits its time limit or is preempted: docs/reliability.md.
defaults:
  - submitit_slurm

# the partition (and qos, account) of your cluster; whether a preempted job comes back on its
# own is the partition's PreemptMode (REQUEUE) and GraceTime, set by the cluster's admins
partition: null
gpus_per_node: 1
tasks_per_node: 1
nodes: 1
cpus_per_task: 8
mem_gb: 32
timeout_min: 240
array_parallelism: 32
# SIGUSR2 this many seconds before the time limit: the run checkpoints at its next step
# boundary and submitit requeues the job, which resumes from its store. It must cover one
# block of steps and the checkpoint (seconds at the paper scale; minutes for 10^8 swimmers)
signal_delay_s: 300
# requeues after a time limit (submitit_slurm's default is 0: the job ends at its first limit);
# a preemption does not count against it
max_num_timeout: 30
additional_parameters:
  requeue: true  # let Slurm itself requeue the job after a preemption or a node failure
setup:
  - export WARP_CACHE_PATH="$HOME/.cache/warp"
