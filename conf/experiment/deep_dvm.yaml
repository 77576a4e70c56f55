# @package _global_
# Deep DVM: periodic deep excursions tracking the isolume, a tail to depth (paper Figs. 3c, 4c)
# Only Pe and W differ between the four presets; every other value is the calibrated shared
# set, the schema's defaults (warp_dvm/config_sections.py and each plug-in's Section; docs/calibration.md).
motility:
  pe: 10
  w: 0.8
