# @package _global_
# One swimmer in constant darkness for one day-night cycle (paper Fig. 2a): rotational noise
# (Pe = 0.1, D_R = 10) and gyrotaxis only; a spiral of ~10 sigma vertical extent.
swarm:
  n: 1
  initial: layer
motility:
  pe: 0.1
light:
  enabled: false
run:
  days: 1
output:
  every: 20
  tracks: 1
  bins: 400
