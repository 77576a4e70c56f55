# @package _global_
# One swimmer in constant darkness for one day-night cycle (paper Fig. 2a): rotational noise
# (Pe = 0.1, D_R = 10) and gyrotaxis; it stays at its niche.
swarm:
  n: 1
  # the mean phenotype, and the W at which it floats in the dark: its night-time strategy velocity
  # just below H, -0.047 w_down under the shared set (Richards' form, R = 1.15 k_d, L = 0.1 k_d),
  # cancels its gyrotactic up-swimming u0 <up.p> = 0.0333 u0 at Pe = 0.1
  # (warp_dvm.scorecard.runs.floating_single_w; tests/test_scorecard.py ties the two)
  phenotype: none
motility:
  pe: 0.1
  w: 0.3511916
light:
  enabled: false
run:
  days: 1
output:
  every: 20
  tracks: 1
