# @package _global_
# The same swimmer under the day-night light cycle (paper Fig. 2b): photokinesis drives
# back-and-forth vertical excursions of ~10^3 sigma and a bimodal vertical speed.
swarm:
  n: 1
  initial: layer
motility:
  pe: 0.1
light:
  enabled: true
run:
  days: 1
output:
  every: 20
  tracks: 1
  bins: 400
