# @package _global_
# The same swimmer under the day-night light cycle (paper Fig. 2b): photokinesis drives
# back-and-forth vertical excursions of ~10^3 sigma and a bimodal vertical speed.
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
  enabled: true
run:
  days: 1
output:
  every: 20
  tracks: 1
  bins: 400
