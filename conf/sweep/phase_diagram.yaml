# @package _global_
# The paper's phase diagram (Fig. 5): 10 Peclet numbers, log-spaced from 0.1 to 100, times 12
# asymmetry ratios W from 0.1 to 1.5 = 120 simulations, every other value shared.
#
#   python -m warp_dvm -m +sweep=phase_diagram                     one Hydra job per point (joblib)
#   python -m warp_dvm -m +sweep=phase_diagram hydra/launcher=submitit_slurm    ... on a Slurm cluster
#   python -m warp_dvm +sweep=phase_diagram sweep.mode=batched    the 120 points as replicas of one
#                                                                  Simulation: one launch per step
# then: python -m warp_dvm.phase_diagram SWEEP_DIR
defaults:
  - override /hydra/launcher: joblib

sweep:
  mode: jobs
  # the grid, in one place (change it with e.g. sweep.pe=[0.1,10] sweep.w=[0.8,1.2]): the job
  # sweep reads it through hydra.sweeper.params, the batched mode directly
  pe: [0.1, 0.2154, 0.4642, 1.0, 2.154, 4.642, 10.0, 21.54, 46.42, 100.0]
  w: [0.1, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9, 1.0, 1.1, 1.2, 1.35, 1.5]
  # independent seeds per point: run.seed, run.seed + 1, ...; phase_diagram averages over them
  replicates: 1
  # batched mode on several GPUs: one process per GPU, each with its part of the grid
  # (benchmarks/multi_gpu_phase_diagram.sh); parts are interleaved so their costs match
  parts: 1
  part: 0

hydra:
  sweeper:
    params:
      motility.pe: ${sweep_values:${sweep.pe}}
      motility.w: ${sweep_values:${sweep.w}}
      +replicate: ${sweep_range:${sweep.replicates}}
