#!/usr/bin/env bash
# One GPU visit for the paper's four regimes under Richards' form of Eq. 3, in stages that each
# resume where the last call stopped (outputs under $WORK, which lasts while the machine stays warm;
# each call copies what it has into $OUT):
#
#   benchmarks/gpu_regimes.sh search      the tiered search of SPACE (default space_stage5.json)
#   benchmarks/gpu_regimes.sh card K      the paper-scale scorecard of the search's K-th best (0, 1)
#   benchmarks/gpu_regimes.sh headline    python -m warp_dvm +experiment=X for the four presets at
#                                         the paper scale, under the search's best set
#   benchmarks/gpu_regimes.sh twincheck   benchmarks/twin_vs_swarm.py swarm under the best set
#   benchmarks/gpu_regimes.sh perf        benchmarks/scaling.py at N = 1e4 and 1e6, both layouts
#
# Several stages in one call: benchmarks/gpu_regimes.sh search card 0 headline ...; LIMIT is the
# call's seconds (default 560).
set -uo pipefail
[ $# -gt 0 ] || { echo "usage: $0 STAGE..." >&2; exit 2; }
WORK=${WORK:-/tmp/visit}
OUT=${OUT:-$WORK/out}
mkdir -p "$WORK" "$OUT"
limit=${LIMIT:-560}
began=$SECONDS
left() { echo $((limit - (SECONDS - began))); }
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"
git rev-parse --short HEAD > "$OUT/commit.txt" 2>/dev/null || true

space=${SPACE:-benchmarks/calibration/space_stage5.json}
found=$WORK/search_$(basename "$space" .json)

search() {  # resumable by chunks of CHUNK candidates (each one batch)
  if [ ! -f "$found/ranking.json" ] && [ "$(left)" -gt 120 ]; then
    timeout "$(left)" python3 -m warp_dvm.scorecard.search "$space" --out "$found" --device cuda \
        --chunk "${CHUNK:-24}" --no-progress >> "$found.log" 2>&1
  fi
  [ -f "$found.log" ] && tail -14 "$found.log"
  mkdir -p "$OUT/$(basename "$found")"
  cp "$found"/*.json* "$found.log" "$OUT/$(basename "$found")/" 2>/dev/null
}

ranked() {  # K: the key=value arguments of the search's K-th best candidate
  python3 - "$found/ranking.json" "$1" <<'PY'
import json, sys
best = json.load(open(sys.argv[1]))["ranking"][int(sys.argv[2])]["candidate"]
print(" ".join(f"{k}={json.dumps(v)}" for k, v in best.items() if k != "single_w"))
PY
}

scorecard() {  # DIR ARGS...: the paper-scale scorecard into DIR, resumable (an unfinished batch
  # continues from its checkpoint, written every 2 minutes), stopped 20 s before the limit
  local dir=$1; shift
  if [ ! -f "$dir/reproduction.json" ] && [ "$(left)" -gt 60 ]; then
    timeout -s TERM $(( $(left) - 20 )) python3 -m warp_dvm.reproduce --scale paper --device cuda \
        --out "$dir" "$@" >> "$dir.log" 2>&1
  fi
  tr '\r' '\n' < "$dir.log" | grep -v '^\s*$' | tail -12
  (cd "$(dirname "$dir")" && tar czf "$OUT/$(basename "$dir").tgz" "$(basename "$dir").log" \
      "$(basename "$dir")/reproduction.json" "$(basename "$dir")/figures" 2>/dev/null)
}

card() {
  [ -f "$found/ranking.json" ] || { echo "no ranking yet"; return 0; }
  local args
  args=$(ranked "$1")
  echo "card $1: $args"
  # shellcheck disable=SC2086  # the candidate's key=value arguments, one word each
  scorecard "$WORK/card_$1" $args
}

headline() {  # each preset as a user runs it, at the paper scale on the GPU
  [ -f "$found/ranking.json" ] || { echo "no ranking yet"; return 0; }
  local args
  args=$(ranked 0)
  mkdir -p "$OUT/headline"
  for x in deep_dvm sinking surface_accumulation shallow_dvm; do
    local dir=$WORK/headline/$x
    if [ ! -f "$dir/summary.json" ] && [ "$(left)" -gt 60 ]; then
      # shellcheck disable=SC2086
      timeout "$(left)" python3 -m warp_dvm +experiment=$x run.device=cuda "hydra.run.dir=$dir" $args \
          > "$dir.log" 2>&1
    fi
    grep -h "mu/Lz" "$dir.log" 2>/dev/null | tail -1
    mkdir -p "$OUT/headline/$x"
    cp "$dir"/summary.json "$dir"/*.png "$dir.log" "$OUT/headline/$x/" 2>/dev/null
  done
}

twincheck() {
  [ -f "$found/ranking.json" ] || { echo "no ranking yet"; return 0; }
  local args
  args=$(ranked 0)
  if [ ! -f "$WORK/twincheck/points.json" ] && [ "$(left)" -gt 90 ]; then
    # shellcheck disable=SC2086
    timeout "$(left)" python3 benchmarks/twin_vs_swarm.py swarm --device cuda --out "$WORK/twincheck" $args \
        > "$WORK/twincheck.log" 2>&1
  fi
  tail -3 "$WORK/twincheck.log"
  mkdir -p "$OUT/twincheck" && cp "$WORK"/twincheck/* "$WORK/twincheck.log" "$OUT/twincheck/" 2>/dev/null
}

perf() {
  if [ ! -f "$WORK/perf.done" ] && [ "$(left)" -gt 100 ]; then
    timeout "$(left)" python3 benchmarks/scaling.py --device cuda --seconds 0.5 --sizes 1e4,1e6 \
        --layouts layer,spread --out "$WORK/perf" > "$WORK/perf.txt" 2>&1 && touch "$WORK/perf.done"
  fi
  tail -8 "$WORK/perf.txt"
  mkdir -p "$OUT/perf" && cp "$WORK"/perf/* "$WORK/perf.txt" "$OUT/perf/" 2>/dev/null
}

while [ $# -gt 0 ]; do
  stage=$1; shift
  case "$stage" in
  search|headline|twincheck|perf) "$stage" ;;
  card) card "$1"; shift ;;
  *) echo "unknown stage $stage" >&2; exit 2 ;;
  esac
done
echo "left: $(left) s"
