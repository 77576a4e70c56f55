#!/usr/bin/env bash
# One GPU visit for the calibration, in stages that each resume where the last call stopped
# (outputs under $WORK, which lasts while the machine stays warm; each call copies what it has
# into $OUT):
#
#   benchmarks/gpu_calibration.sh visit    every stage below in turn, within LIMIT seconds,
#                                          skipping those done by an earlier call (or name
#                                          several stages: ... search winner tests)
#   benchmarks/gpu_calibration.sh check    the engine side by side with the one before the split
#   benchmarks/gpu_calibration.sh paper    the paper-scale scorecard of the shared set
#   benchmarks/gpu_calibration.sh search   a search (SPACE=benchmarks/calibration/space_stage1.json),
#                                          into $WORK/search_NAME
#   benchmarks/gpu_calibration.sh winner   the paper-scale scorecard of that search's winner
#   benchmarks/gpu_calibration.sh candidate  the paper-scale scorecard of the shared set changed by
#                                          SETS="KEY=VALUE ..." (and the single swimmer's W by
#                                          SINGLE_W), into $WORK/paper_KEY_VALUE...
#   benchmarks/gpu_calibration.sh tests    CUDA physics of the plug-in engine
#
# OLD=DIR: a copy of the engine before the split (warp_dvm, conf, benchmarks of that commit).
set -uo pipefail
[ $# -gt 0 ] || { echo "usage: $0 STAGE..." >&2; exit 2; }
WORK=${WORK:-/tmp/visit}
OUT=${OUT:-$WORK/out}
mkdir -p "$WORK" "$OUT"
export PYTHONPATH=${PYTHONPATH:-}
limit=${LIMIT:-560}
began=$SECONDS
left() { echo $((limit - (SECONDS - began))); }
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"

check() {  # each engine twice, alternating; a run done by an earlier call is kept
  for round in 1 2; do
    for engine in new old; do
      name=perf_${engine}_$round
      if [ ! -f "$WORK/$name.done" ] && [ "$(left)" -gt 130 ]; then
        if [ "$engine" = old ]; then root=${OLD:?OLD}; else root=$PWD; fi
        (cd "$root" && PYTHONPATH=$root:$PYTHONPATH timeout 125 python3 benchmarks/scaling.py --device cuda \
            --seconds 0.5 --sizes 1e6 --layouts layer --batch --out "$WORK/$name" --commit "$engine") \
            > "$WORK/$name.txt" 2>&1 && touch "$WORK/$name.done"
      fi
      [ -f "$WORK/$name.txt" ] && { tail -4 "$WORK/$name.txt"; cp "$WORK/$name.txt" "$OUT/"; }
      for f in "$WORK/$name"/*.json; do [ -f "$f" ] && cp "$f" "$OUT/${name}_$(basename "$f")"; done
    done
  done
}

scorecard() {  # DIR ARGS...: the paper-scale scorecard into DIR, resumable (an unfinished batch
  # continues from its checkpoint, written every 2 minutes), stopped 20 s before the limit
  local dir=$1; shift
  if [ ! -f "$dir/reproduction.json" ] && [ "$(left)" -gt 60 ]; then
    timeout -s TERM $(( $(left) - 20 )) python3 -m warp_dvm.reproduce --scale paper --device cuda \
        --out "$dir" "$@" >> "$dir.log" 2>&1
  fi
  tr '\r' '\n' < "$dir.log" | grep -v '^\s*$' | tail -45
  (cd "$(dirname "$dir")" && tar czf "$OUT/$(basename "$dir").tgz" "$(basename "$dir").log" \
      "$(basename "$dir")/reproduction.json" "$(basename "$dir")/figures" 2>/dev/null)
}

paper() { scorecard "$WORK/paper"; }

space=${SPACE:-benchmarks/calibration/space_stage1.json}
found=$WORK/search_$(basename "$space" .json)

search() {  # resumable by chunks of CHUNK candidates (each one batch)
  if [ ! -f "$found/ranking.json" ] && [ "$(left)" -gt 120 ]; then
    timeout "$(left)" python3 -m warp_dvm.scorecard.search "$space" --out "$found" --device cuda \
        --chunk "${CHUNK:-24}" --mix-days --no-progress >> "$found.log" 2>&1
  fi
  [ -f "$found.log" ] && tail -14 "$found.log"
  mkdir -p "$OUT/$(basename "$found")"
  cp "$found"/*.json* "$found.log" "$OUT/$(basename "$found")/" 2>/dev/null
}

winner() {  # the search's best candidate at the paper scale, resumable as paper
  [ -f "$found/ranking.json" ] || return 0
  python3 - "$found/ranking.json" > "$found.winner" <<'PY'
import functools, json, sys
from warp_dvm.config import Config
from warp_dvm.scorecard.runs import single_w
best = json.load(open(sys.argv[1]))["ranking"][0]["candidate"]
shared = Config()
get = lambda key: functools.reduce(getattr, key.split("."), shared)
if all(abs(get(k) - v) <= 0.01 * abs(v) if isinstance(v, float) else get(k) == v
       for k, v in best.items() if k != "single_w") and abs(best.get("single_w", single_w(shared)) - single_w(shared)) <= 0.01 * single_w(shared):
    sys.exit(3)  # the shared set (to its rounding), whose paper scale the stage paper ran
args = [f"{k}={json.dumps(v)}" for k, v in best.items() if k != "single_w"]
if "single_w" in best:
    args.append(f"--single-w {best['single_w']}")
print(" ".join(args))
PY
  [ $? = 3 ] && { echo "the winner is the shared set"; return 0; }
  cat "$found.winner"
  # shellcheck disable=SC2046  # the winner's key=value arguments, one word each
  scorecard "$found.paper" $(cat "$found.winner")
}

candidate() {
  local sets=${SETS:?SETS} args=()
  for item in $sets; do args+=("$item"); done
  [ -n "${SINGLE_W:-}" ] && args+=(--single-w "$SINGLE_W")
  scorecard "$WORK/paper_$(echo "$sets" | tr -c 'A-Za-z0-9\n' _)" "${args[@]}"
}

tests() {
  if [ ! -f "$WORK/tests.done" ] && [ "$(left)" -gt 130 ]; then
    WARP_DVM_TEST_DEVICE=cuda timeout 120 python3 -m pytest -q -x tests/test_plugins.py -k "not command_line" \
        -p no:cacheprovider > "$WORK/tests.txt" 2>&1 && touch "$WORK/tests.done"
  fi
  [ -f "$WORK/tests.txt" ] && { tail -5 "$WORK/tests.txt"; cp "$WORK/tests.txt" "$OUT/cuda_tests.txt"; }
}

for stage in "$@"; do
  case "$stage" in
  visit) check; paper; search; winner; tests ;;
  check|paper|search|winner|candidate|tests) "$stage" ;;
  *) echo "unknown stage $stage" >&2; exit 2 ;;
  esac
done
echo "left: $(left) s"
ls -la "$OUT"
