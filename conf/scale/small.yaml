# A CPU-sized swarm with the same physics: same column, niche, light, time step and days, and
# the same swimmers per unit area (so a crowded layer packs alike), 25x fewer swimmers.
swarm:
  n: 400
domain:
  lx: 8.0
  ly: 8.0
