# The calibrated paper scale (docs/calibration.md) is the schema's defaults: no change.
swimmers: 1.0
side: 1.0
