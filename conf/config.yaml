# warp_dvm: the composition of a run. It holds no key of the model: every key and its default
# (the calibrated shared set) is the structured schema warp_dvm_schema, the dataclasses of
# warp_dvm/config_sections.py; a plug-in's params default to its own Section (interaction.params
# of wca in warp_dvm/forces/wca.py, strategy.params of paper, Eq. 3's L, R and readings, in
# warp_dvm/strategies/paper.py and of target_depth in warp_dvm/strategies/target_depth.py; the
# flows' also in conf/flow/KIND.yaml). `python -m warp_dvm --cfg job` prints them all, docs/parameters.md
# lists them. Units: sigma = 1 (diameter), tau_G = 1. Experiments in conf/experiment/ override a
# few of them; see README.md for their meaning.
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
