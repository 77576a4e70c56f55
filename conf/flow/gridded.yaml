# A field u, v, w on (z, y, x) or (time, z, y, x) read with xarray from a Zarr store or a NetCDF
# file, interpolated trilinearly, periodic in x and y (docs/species_and_flow.md: what is checked).
kind: gridded
params:
  path: ???        # the file: flow.params.path=currents.zarr
  u: u             # the velocity components' names in the file
  v: v
  w: w             # along the z coordinate's positive direction
  sigma_m: null    # the swimmer diameter in metres, for a file in SI units
  tau_g_s: null    # tau_G in seconds, for a file in SI units
