# warp_dvm: every key of the model, with its default. Units: sigma = 1 (diameter), tau_G = 1.
# Experiments in conf/experiment/ override a few of these; see README.md for their meaning.
defaults:
  - warp_dvm_schema
  - flow: none   # the background flow: none, uniform, linear_shear, shear_layer, taylor_green, gridded
  - override hydra/help: warp_dvm   # python -m warp_dvm --help (conf/hydra/help/warp_dvm.yaml)
  - _self_

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  # the job writes .hydra/ itself once it holds the run folder's lock (warp_dvm/lock.py), so
  # that a run refused because another writes into the folder leaves that one's record alone
  output_subdir: null
