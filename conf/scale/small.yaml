# A CPU-sized swarm with the same physics: the same column, niche, light, time step and days,
# and the same swimmers per unit area (so a crowded layer packs alike): N / 25, lx and ly / 5.
swimmers: 0.04
side: 0.2
