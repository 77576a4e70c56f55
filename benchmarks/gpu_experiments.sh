#!/usr/bin/env bash
# The main job at the calibrated paper scale on one GPU (python -m warp_dvm +experiment=deep_dvm,
# N = 10^4, 4 days), timed, with its figures and summary in $OUT/deep_dvm.
set -u
OUT=${OUT:-benchmarks/results}
mkdir -p "$OUT"
start=$(date +%s.%N)
python -m warp_dvm +experiment=deep_dvm run.device=cuda ${EXTRA:-} hydra.run.dir="$OUT/deep_dvm" 2>&1 \
    | grep -v "^Warp CUDA" | tail -n 8
end=$(date +%s.%N)
rm -rf "$OUT/deep_dvm/run.zarr/checkpoint"
python -c "import sys; print(f'deep_dvm wall time {float(sys.argv[2]) - float(sys.argv[1]):.1f} s')" "$start" "$end"
cat "$OUT/deep_dvm/summary.json" 2>/dev/null | head -c 1500
nvidia-smi --query-gpu=name --format=csv,noheader
