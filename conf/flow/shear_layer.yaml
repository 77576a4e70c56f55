# A localized shear layer: u_x(z) = shear thickness tanh((z - depth) / thickness), the shear
# du_x/dz = shear sech^2((z - depth) / thickness) peaking at depth. Gyrotactic swimmers tumble
# where it exceeds 2 / tau_G.
kind: shear_layer
params:
  shear: 4.0       # peak du_x/dz [1 / tau_G]
  depth: null      # of the layer [sigma]; null = mid-column
  thickness: 5.0   # half-thickness [sigma]
