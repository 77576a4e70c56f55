# @package _global_
# Sinking: progressive descent, a broad flat n(z) below H (paper Figs. 3d, 4d)
# Only Pe and W differ between the four presets; every other value is the calibrated shared
# set, the schema's defaults (warp_dvm/config_sections.py and each plug-in's Section; docs/calibration.md).
motility:
  pe: 10
  w: 1.2
