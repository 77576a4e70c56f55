# @package _global_
# Shallow DVM: a thin layer trapped at H with shallow synchronized dives (paper Figs. 3b, 4b)
# Only Pe and W differ between the four presets; every other value is the calibrated shared
# set, the schema's defaults (warp_dvm/config_sections.py and each plug-in's Section; docs/calibration.md).
motility:
  pe: 0.1
  w: 0.1
