# @package _global_
# Surface Accumulation: swarm in the upper 10%, peak at H, second peak at the surface (paper Figs. 3a, 4a)
# Only Pe and W differ between the four presets; every other value is the calibrated shared
# set, the schema's defaults (warp_dvm/config_sections.py and each plug-in's Section; docs/calibration.md).
motility:
  pe: 100
  w: 0.1
