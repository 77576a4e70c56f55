# @package _global_
# One swimmer in constant darkness for one day-night cycle (paper Fig. 2a): rotational noise
# (Pe = 0.1, D_R = 10) and gyrotaxis; it stays at its niche, a vertical excursion of ~25 sigma.
swarm:
  n: 1
  # the mean phenotype, and the W for which the night-time strategy velocity vanishes below H:
  # 1/2 w_up (1 + T) + w_down (T - 1/2) = 0 at W = (1 + T) / (1 - 2 T), T = tanh(-k_d / L) = -0.149
  phenotype: none
motility:
  pe: 0.1
  w: 0.6558288
light:
  enabled: false
run:
  days: 1
output:
  every: 20
  tracks: 1
