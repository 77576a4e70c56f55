#!/usr/bin/env bash
# The phase diagram on one GPU, as batched Simulations: the 120 points of
# conf/sweep/phase_diagram.yaml in PARTS interleaved parts (their costs match), one process per
# part in $PD_DIR/part$K, all at once (CONCURRENT=1, the default) or one after another.
# A part unfinished LIMIT seconds after the start is stopped with SIGTERM (it checkpoints; the
# log then says exit 124), and checkpoints are also written every 10 frames; running the
# script again with the same settings resumes the unfinished parts (python -m
# warp_dvm.phase_diagram refuses to aggregate parts made with other settings).
# EXTRA adds overrides, e.g. a smaller swarm at the same areal density. PACK=DIR also writes
# every complete part, its log and wall time as DIR/part$K.tgz (to carry parts away from a
# machine one by one). SAVE=DIR writes every unfinished part with its last checkpoint (the other
# slot left out) as DIR/part$K.resume.tar.00, .01, ... (15 MiB pieces); RESTORE=DIR unpacks such
# pieces into $PD_DIR for parts it does not hold yet, so a run can go on on another machine.
# ONLY="K ..." runs only those parts (the rest of a diagram whose other parts are done elsewhere).
# Aggregate with python -m warp_dvm.phase_diagram $PD_DIR.
#   PARTS=4 EXTRA="swarm.n=1000 domain.lx=12.649 domain.ly=12.649" benchmarks/gpu_phase_diagram.sh
#   PARTS=2 SCALE=small benchmarks/gpu_phase_diagram.sh
set -u
OUT=${OUT:-outputs/benchmarks}
PD_DIR=${PD_DIR:-$OUT/phase_diagram}
PARTS=${PARTS:-1}
LIMIT=${LIMIT:-86400}
CONCURRENT=${CONCURRENT:-1}
EVERY=${EVERY:-15000}
t0=$(date +%s)
for k in ${ONLY:-}; do
  [[ "$k" =~ ^[0-9]+$ ]] && [ "$k" -lt "$PARTS" ] || { echo "ONLY: '$k' is not a part in 0..$((PARTS - 1)) (list them with spaces)" >&2; exit 2; }
done
mkdir -p "$PD_DIR" ${PACK:+"$PACK"} ${SAVE:+"$SAVE"}
# wanted K: part K is to run here (every part, or those in ONLY)
wanted() { [ -z "${ONLY:-}" ] || [[ " $ONLY " == *" $1 "* ]]; }
# store_attr NAME STORE: one attribute of a run store (its status, the slot of its last checkpoint)
store_attr() { python -c "import sys, zarr; print(zarr.open_group(sys.argv[2], mode='r').attrs.get(sys.argv[1]))" "$1" "$2" 2>/dev/null; }
run_part() {
  local k=$1 start left rc
  start=$(date +%s.%N)
  left=$(( LIMIT - ($(date +%s) - t0) ))
  [ "$left" -gt 20 ] || return 0
  # shellcheck disable=SC2086
  timeout -s TERM "$left" python -m warp_dvm +sweep=phase_diagram sweep.mode=batched sweep.parts="$PARTS" \
      sweep.part="$k" run.scale="${SCALE:-paper}" run.device="${DEVICE:-cuda}" output.every="$EVERY" \
      output.checkpoint_every=$((10 * EVERY)) output.figures=false run.resume=true ${EXTRA:-} \
      hydra.run.dir="$PD_DIR/part$k" >> "$PD_DIR/part$k.log" 2>&1
  rc=$?
  echo "part $k: exit $rc, $(python -c "import sys, time; print(f'{time.time() - float(sys.argv[1]):.1f}')" "$start") s" \
      | tee -a "$PD_DIR/part$k.wall_seconds"
}
for ((k = 0; k < PARTS; k++)); do
  wanted "$k" || continue
  if [ -n "${RESTORE:-}" ] && [ ! -e "$PD_DIR/part$k" ] && [ -e "$RESTORE/part$k.resume.tar.00" ]; then
    cat "$RESTORE/part$k.resume.tar."* | tar xf - -C "$PD_DIR" && echo "part $k: restored from $RESTORE"
  fi
done
for ((k = 0; k < PARTS; k++)); do
  wanted "$k" || continue
  [ "$(store_attr status "$PD_DIR/part$k/run.zarr")" = "complete" ] && continue
  if [ "$CONCURRENT" = 1 ]; then run_part "$k" & else run_part "$k"; fi
done
wait
done_parts=0 wanted_parts=$PARTS
for ((k = 0; k < PARTS; k++)); do
  wanted "$k" || { wanted_parts=$((wanted_parts - 1)); continue; }
  grep -v "^Warp CUDA" "$PD_DIR/part$k.log" | tail -n 2
  if [ "$(store_attr status "$PD_DIR/part$k/run.zarr")" = "complete" ]; then
    rm -rf "$PD_DIR/part$k/run.zarr/checkpoint"
    done_parts=$((done_parts + 1))
    [ -n "${PACK:-}" ] && tar czf "$PACK/part$k.tgz" -C "$PD_DIR" "part$k" "part$k.log" "part$k.wall_seconds"
  elif [ -n "${SAVE:-}" ] && [ -e "$PD_DIR/part$k/run.zarr" ]; then
    slot=$(store_attr checkpoint "$PD_DIR/part$k/run.zarr")
    other=$([ "$slot" = a ] && echo b || echo a)
    rm -f "$SAVE/part$k.resume.tar."*
    tar cf - -C "$PD_DIR" --exclude="part$k/run.zarr/checkpoint/$other" "part$k" "part$k.log" "part$k.wall_seconds" \
        | split -b 15M -d - "$SAVE/part$k.resume.tar."
    echo "part $k: saved at checkpoint $slot, $(du -cb "$SAVE/part$k.resume.tar."* | tail -n 1 | cut -f 1) bytes"
  fi
done
echo "$done_parts of $wanted_parts parts complete; wall time of this call: $(( $(date +%s) - t0 )) s"
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name --format=csv,noheader
[ "$done_parts" = "$wanted_parts" ]
