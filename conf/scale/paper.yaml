# The calibrated paper scale (docs/calibration.md): what a GPU runs by default.
swarm:
  n: 10000
domain:
  lx: 40.0
  ly: 40.0
