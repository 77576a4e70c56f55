#!/usr/bin/env bash
# The phase diagram on one GPU, as batched Simulations: the 120 points of
# conf/sweep/phase_diagram.yaml in PARTS interleaved parts (their costs match), one process per
# part in $PD_DIR/part$K, all at once (CONCURRENT=1, the default) or one after another. A part
# unfinished LIMIT seconds after the start is stopped with SIGTERM (it checkpoints and exits
# 143), and checkpoints are also written every 10 frames; running the script again resumes
# the unfinished parts. EXTRA adds overrides, e.g. a smaller swarm at the same areal density.
# Finished parts are copied, without checkpoints, into $OUT/phase_diagram; aggregate them with
# python -m warp_dvm.phase_diagram $OUT/phase_diagram.
#   PARTS=2 LIMIT=540 SCALE=small benchmarks/gpu_phase_diagram.sh
set -u
OUT=${OUT:-benchmarks/results}
PD_DIR=${PD_DIR:-/tmp/phase_diagram}
PARTS=${PARTS:-1}
LIMIT=${LIMIT:-3600}
CONCURRENT=${CONCURRENT:-1}
EVERY=${EVERY:-15000}
t0=$(date +%s)
mkdir -p "$PD_DIR" "$OUT/phase_diagram"
status() { python -c "import sys, zarr; print(zarr.open_group(sys.argv[1], mode='r').attrs.get('status'))" "$1" 2>/dev/null; }
run_part() {
  local k=$1 dir="$PD_DIR/part$1" start left
  start=$(date +%s.%N)
  left=$(( LIMIT - ($(date +%s) - t0) ))
  [ "$left" -gt 20 ] || return 0
  # shellcheck disable=SC2086
  timeout -s TERM "$left" python -m warp_dvm +sweep=phase_diagram sweep.mode=batched sweep.parts="$PARTS" \
      sweep.part="$k" run.scale="${SCALE:-paper}" run.device="${DEVICE:-cuda}" output.every="$EVERY" output.checkpoint_every=$((10 * EVERY)) \
      output.figures=false run.resume=true ${EXTRA:-} hydra.run.dir="$dir" > "$PD_DIR/part$k.log" 2>&1
  echo "part $k: exit $?, $(python -c "import sys, time; print(f'{time.time() - float(sys.argv[1]):.1f}')" "$start") s" \
      | tee -a "$PD_DIR/part$k.wall_seconds"
}
for ((k = 0; k < PARTS; k++)); do
  [ "$(status "$PD_DIR/part$k/run.zarr")" = "complete" ] && continue
  if [ "$CONCURRENT" = 1 ]; then run_part "$k" & else run_part "$k"; fi
done
wait
for ((k = 0; k < PARTS; k++)); do
  grep -v "^Warp CUDA" "$PD_DIR/part$k.log" | tail -n 2
  cp "$PD_DIR/part$k.wall_seconds" "$OUT/phase_diagram/" 2>/dev/null
  if [ "$(status "$PD_DIR/part$k/run.zarr")" = "complete" ]; then
    rm -rf "$OUT/phase_diagram/part$k"
    cp -r "$PD_DIR/part$k" "$OUT/phase_diagram/" && rm -rf "$OUT/phase_diagram/part$k/run.zarr/checkpoint"
  fi
done
echo "wall time of this call: $(( $(date +%s) - t0 )) s"
nvidia-smi --query-gpu=name --format=csv,noheader
