#!/usr/bin/env bash
# The main job at the calibrated paper scale on one GPU (python -m warp_dvm +experiment=deep_dvm,
# N = 10^4, 4 days), timed, with its figures and summary in $OUT/deep_dvm. Run again, it
# resumes an unfinished run (and refuses a finished one).
set -u -o pipefail
OUT=${OUT:-outputs/benchmarks}
mkdir -p "$OUT"
start=$(date +%s.%N)
# shellcheck disable=SC2086
python -m warp_dvm +experiment=deep_dvm run.device=cuda run.resume=true ${EXTRA:-} hydra.run.dir="$OUT/deep_dvm" 2>&1 \
    | grep -v "^Warp CUDA" | tail -n 8
rc=$?
end=$(date +%s.%N)
python -c "import sys; print(f'deep_dvm: exit {sys.argv[3]}, wall time {float(sys.argv[2]) - float(sys.argv[1]):.1f} s')" \
    "$start" "$end" "$rc"
if [ "$rc" = 0 ]; then
  rm -rf "$OUT/deep_dvm/run.zarr/checkpoint"  # complete: the checkpoint is not needed
  head -c 1500 "$OUT/deep_dvm/summary.json"
fi
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name --format=csv,noheader
exit "$rc"
