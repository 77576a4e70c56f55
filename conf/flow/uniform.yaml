# A uniform current u = (u_x, u_y, u_z) [sigma / tau_G], u_z positive downward.
kind: uniform
params:
  u_x: 0.5
  u_y: 0.0
  u_z: 0.0
