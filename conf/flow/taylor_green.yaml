# Taylor-Green cells in the vertical (x, z) plane: u_x = speed sin(k_x x) cos(k_z z),
# u_z = -speed (k_x / k_z) cos(k_x x) sin(k_z z), k_x = 2 pi cells_x / lx, k_z = pi / cell_height.
kind: taylor_green
params:
  speed: 1.0          # [sigma / tau_G]
  cells_x: 1          # periods across lx (two counter-rotating cells each)
  cell_height: null   # [sigma]; null = square cells, lx / (2 cells_x)
