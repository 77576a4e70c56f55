#!/usr/bin/env bash
# One GPU visit for the calibration, in stages that each fit one device call and resume where
# the last one stopped (outputs under $WORK, which lasts while the machine stays warm; each
# stage copies what it has into $OUT):
#
#   benchmarks/gpu_calibration.sh check    CUDA physics of the plug-in engine, and the engine
#                                          side by side with the one before the split
#   benchmarks/gpu_calibration.sh search   the stage-1 search (benchmarks/calibration/space_stage1.json)
#   benchmarks/gpu_calibration.sh paper    the paper-scale scorecard of the search's winner
#
# OLD=DIR: a copy of the engine before the split (warp_dvm, conf, benchmarks of that commit).
set -uo pipefail
stage=${1:?stage}
WORK=${WORK:-/tmp/visit}
OUT=${OUT:-$WORK/out}
mkdir -p "$WORK" "$OUT"
export PYTHONPATH=${PYTHONPATH:-}
limit=${LIMIT:-560}
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"
case "$stage" in
check)
  WARP_DVM_TEST_DEVICE=cuda timeout 240 python3 -m pytest -q -x tests/test_plugins.py tests/test_light_strategy.py \
      -k "not command_line" -p no:cacheprovider 2>&1 | tail -5 | tee "$OUT/cuda_tests.txt"
  for round in 1 2; do
    for engine in new old; do
      if [ "$engine" = old ]; then root=${OLD:?OLD}; else root=.; fi
      (cd "$root" && PYTHONPATH=$PWD:$PYTHONPATH timeout 150 python3 benchmarks/scaling.py --device cuda --seconds 0.5 \
          --sizes 1e6 --layouts layer --batch --out "$WORK/perf_${engine}_$round" --commit "$engine") \
          > "$OUT/perf_${engine}_$round.txt" 2>&1
      tail -6 "$OUT/perf_${engine}_$round.txt"
      cp "$WORK/perf_${engine}_$round"/*.json "$OUT/" 2>/dev/null
      for f in "$WORK/perf_${engine}_$round"/*.json; do cp "$f" "$OUT/perf_${engine}_${round}_$(basename "$f")"; done
    done
  done
  ;;
search)
  timeout "$limit" python3 -m warp_dvm.scorecard.search benchmarks/calibration/space_stage1.json --out "$WORK/search" \
      --device cuda --chunk 24 --no-progress 2>&1 | tail -20
  cp "$WORK/search"/*.json* "$OUT/" 2>/dev/null
  ;;
paper)
  if [ ! -f "$WORK/winner.txt" ]; then
    python3 - "$WORK/search/ranking.json" > "$WORK/winner.txt" <<'PY'
import json, sys
best = json.load(open(sys.argv[1]))["ranking"][0]
fixed = json.load(open("benchmarks/calibration/space_stage1.json"))["fixed"]
sets = {**{k: v for k, v in fixed.items() if k != "run.days"}, **{k: v for k, v in best["candidate"].items() if k != "single_w"}}
args = [f"--set {k}={json.dumps(v)}" for k, v in sets.items()]
if "single_w" in best["candidate"]:
    args.append(f"--single-w {best['candidate']['single_w']}")
print(" ".join(args))
PY
  fi
  cat "$WORK/winner.txt"
  timeout -s TERM "$limit" python3 -m warp_dvm.reproduce --scale paper --device cuda --out "$WORK/paper" \
      --seeds "${SEEDS:-3}" --no-progress $(cat "$WORK/winner.txt") 2>&1 | tail -50
  mkdir -p "$OUT/paper"
  cp -r "$WORK/paper/reproduction.json" "$WORK/paper/figures" "$OUT/paper/" 2>/dev/null
  cp "$WORK/winner.txt" "$OUT/"
  ;;
esac
ls -la "$OUT"
