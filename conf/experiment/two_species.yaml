# @package _global_
# Two species sharing the column (docs/species_and_flow.md): a deep migrator, the Deep DVM preset
# (Pe = 10, W = 0.8) of diameter 1.5 sigma (a larger zooplankter), and a surface dweller, the
# Surface Accumulation preset (Pe = 100, W = 0.1) of diameter sigma, each half the swarm. They
# share the light, the niche H and the calibrated strategy, and exclude each other's volume at
# sigma_ij = (sigma_i + sigma_j) / 2; the store, the analysis and the figures give each its own
# C_h(z, t), n(z), mu / Lz, alpha and regime.
swarm:
  n: 10000             # 400 at the small scale
  species:
    - name: deep_migrator
      n: 5000
      diameter: 1.5
      motility:
        pe: 10
        w: 0.8
    - name: surface_dweller
      n: 5000
      motility:
        pe: 100
        w: 0.1
