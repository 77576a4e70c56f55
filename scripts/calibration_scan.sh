#!/usr/bin/env bash
# A scan of the shared unknowns (tau_day x L) with the four presets as replicas of one
# interacting swarm each; one JSON line and one .npz (C_h of each preset) per point in $OUT.
# Used for docs/calibration.md:  OUT=dir scripts/calibration_scan.sh [N_PER_PRESET] [SIDE]
set -u
OUT=${OUT:-calibration}
N=${1:-2500}
SIDE=${2:-20}
mkdir -p "$OUT"
for td in ${TAU_DAYS:-700 1000 1500}; do
  for L in ${SENSITIVITIES:-0.001 0.0015 0.002}; do
    name="t${td}_L${L}"
    timeout ${POINT_TIMEOUT:-120} python scripts/calibrate.py --save="$OUT/$name.npz" swarm.n=$N domain.lx=$SIDE \
      domain.ly=$SIDE interaction.enabled=true light.tau_day=$td strategy.params.l=$L run.dt=${DT:-0.005} \
      ${EXTRA:-} 2>&1 | grep '^{' | tee -a "$OUT/scan.jsonl"
  done
done
