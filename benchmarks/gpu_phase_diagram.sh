#!/usr/bin/env bash
# Part of the paper-scale phase diagram on one GPU, as one batched Simulation (12 W values
# times the Peclet numbers in PE, 10^4 swimmers each). Stores land in $OUT/part$PART
# (checkpoints dropped, frames every 15000 steps to keep them small); aggregate the parts
# with python -m warp_dvm.phase_diagram DIR afterwards.
#   PART=1 PE="[0.1,0.2154,0.4642,1.0,2.154]" benchmarks/gpu_phase_diagram.sh
set -u
OUT=${OUT:-benchmarks/results}
PART=${PART:-1}
PE=${PE:-"[0.1,0.2154,0.4642,1.0,2.154,4.642,10.0,21.54,46.42,100.0]"}
start=$(date +%s.%N)
python -m warp_dvm +sweep=phase_diagram sweep.mode=batched "sweep.pe=$PE" run.scale=paper run.device=cuda \
    output.every=15000 output.figures=false hydra.run.dir="$OUT/part$PART" 2>&1 | grep -v "^Warp CUDA" | tail -n 5
end=$(date +%s.%N)
rm -rf "$OUT/part$PART/run.zarr/checkpoint"
python - "$OUT/part$PART" "$start" "$end" <<'PY'
import json, sys
d, s, e = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
json.dump({"seconds": e - s}, open(f"{d}/timing.json", "w"))
print(f"part wall time {e - s:.1f} s")
PY
nvidia-smi --query-gpu=name --format=csv,noheader
