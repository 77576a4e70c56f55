# @package _global_
# One swimmer in constant darkness for one day-night cycle (paper Fig. 2a): rotational noise
# (Pe = 0.1, D_R = 10) and gyrotaxis only; a spiral of ~10 sigma vertical extent.
swarm:
  n: 1
  initial: layer
  # one swimmer: the mean phenotype, and a W for which the night-time strategy velocity
  # nearly vanishes below H (1/2 w_up (1 + T) + w_down (T - 1/2) = 0.05 with T = tanh(-k_d / L)),
  # so that in the dark the swimmer stays at its niche as in the paper's Fig. 2a
  phenotype: none
motility:
  pe: 0.1
  w: 0.2
light:
  enabled: false
run:
  days: 1
output:
  every: 20
  tracks: 1
  bins: 400
