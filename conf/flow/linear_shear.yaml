# A horizontal current sheared uniformly in depth: u_x(z) = shear (z - depth).
kind: linear_shear
params:
  shear: 0.01   # du_x/dz [1 / tau_G]
  depth: null   # at rest there [sigma]; null = mid-column
