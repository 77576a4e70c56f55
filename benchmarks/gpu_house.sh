#!/usr/bin/env bash
# One GPU visit for a reorganisation of the engine and for the GPU peer, in stages that resume:
#
#   bits   the fingerprints of benchmarks/gpu_fingerprints.py for the tree before (OLD) and this
#          tree, on the card: a reorganisation keeps the bits on the GPU as the CPU tests hold them
#   speed  benchmarks/scaling.py at 1e4 and 1e6 (layer, spread), OLD and this tree alternating
#          twice, so that the ratio is read on one warm card
#   peer   benchmarks/peers/gamdpy_race.py: the peer's MSD check, then peer and engine
#          alternating twice at 1e4 and 1e6
#
#   OLD=.device/old WORK=/tmp/house bash benchmarks/gpu_house.sh "bits speed peer"
#
# OLD is an archive of the tree before (git archive COMMIT warp_dvm benchmarks/scaling.py conf
# pyproject.toml). A stage that finished leaves WORK/STAGE.done and is skipped when the script runs
# again on the same machine; each stage's files are copied to $OUT as it ends.
set -u
OLD=${OLD:-.device/old}
WORK=${WORK:-/tmp/house}
STAGES=${1:-bits speed peer}
mkdir -p "$WORK"
export PYTHONPATH=/tmp/site${PYTHONPATH:+:$PYTHONPATH}
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$WORK/card.txt"

finish() { touch "$WORK/$1.done"; [ -n "${OUT:-}" ] && cp -r "$WORK"/. "$OUT"/; }

for stage in $STAGES; do
  [ -e "$WORK/$stage.done" ] && { echo "== $stage: done before"; continue; }
  echo "== $stage $(date +%T)"
  case $stage in
    bits)
      python benchmarks/gpu_fingerprints.py --root "$OLD" > "$WORK/bits_old.json" || exit 1
      python benchmarks/gpu_fingerprints.py --root . > "$WORK/bits_new.json" || exit 1
      if cmp -s "$WORK/bits_old.json" "$WORK/bits_new.json"; then echo "bits: the same"; else
        echo "bits: DIFFER"; diff "$WORK/bits_old.json" "$WORK/bits_new.json"; fi ;;
    speed)
      for round in 1 2; do
        for tree in old new; do
          root=$([ $tree = old ] && echo "$OLD" || echo .)
          python "$root/benchmarks/scaling.py" --device cuda --sizes 1e4,1e6 --out "$WORK/speed_${tree}_$round" \
            > "$WORK/speed_${tree}_$round.log" 2>&1 || { tail -20 "$WORK/speed_${tree}_$round.log"; exit 1; }
          tail -6 "$WORK/speed_${tree}_$round.log"
        done
      done ;;
    peer)
      python -c "import numba, numba.cuda as c, gamdpy; print('numba', numba.__version__, 'gamdpy', gamdpy.__version__, c.get_current_device().name)" || exit 1
      python benchmarks/peers/gamdpy_race.py msd --out "$WORK/peer" || echo "peer MSD check FAILED"
      for round in 1 2; do
        python benchmarks/peers/gamdpy_race.py peer --out "$WORK/peer" || exit 1
        python benchmarks/peers/gamdpy_race.py engine --out "$WORK/peer" || exit 1
      done
      python benchmarks/peers/gamdpy_race.py table "$WORK/peer" ;;
  esac
  finish "$stage"
done
