# The calibrated paper scale (docs/calibration.md) is what conf/config.yaml holds: no change.
swimmers: 1.0
side: 1.0
