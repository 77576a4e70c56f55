# @package _global_
# Gyrotactic trapping (Durham, Kessler and Stocker, Science 2009): swimmers that swim up by
# gyrotaxis alone (no light, no strategy) in a horizontal current whose shear peaks at 4 / tau_G,
# twice the critical 2 / tau_G, in a layer at 100 sigma. Where S tau_G / 2 > 1 they tumble and no
# longer rise, so those from below pile up in a thin layer at the depth where the shear reaches
# the critical value; those above swim on to the surface (docs/species_and_flow.md).
defaults:
  - override /flow: shear_layer
  - _self_

swarm:
  n: 2500            # 100 at the small scale (1.6 swimmers per sigma^2, a layer a few sigma thick)
  initial: uniform   # spread over the column
domain:
  lz: 300.0
motility:
  pe: 10.0           # D_R = 0.1: lambda = 1 / (D_R tau_G) = 10, a well-aligned swimmer
  tau_g: 1.0
light:
  enabled: false
strategy:
  enabled: false
  h: 100.0           # (no strategy: H marks the layer's depth in the figures)
flow:
  params:
    shear: 4.0       # peak du_x/dz [1 / tau_G], S tau_G / 2 = 2
    depth: 100.0
    thickness: 6.0   # S(z) > 2 / tau_G within 5.3 sigma of the layer's centre
run:
  steps: 125000      # 250 tau_G: a swimmer from the bottom rises 200 sigma to the layer
output:
  every: 1250
  bins: 300
analysis:
  window_start: 0.1  # days of tau_day = 1500 tau_G: the last 100 tau_G
