#!/usr/bin/env bash
# The phase diagram on every GPU of one host, batched mode split across GPUs: one process per
# GPU (CUDA_VISIBLE_DEVICES), each with an interleaved part of the 120 grid points, then one
# aggregation over all parts. Prints the wall time, for the scaling against one GPU:
#   GPUS=1 benchmarks/multi_gpu_phase_diagram.sh DIR1 ; GPUS=2 benchmarks/multi_gpu_phase_diagram.sh DIR2
# The other way, one Hydra job per grid point with jobs taking the GPUs in turn:
#   python -m warp_dvm -m +sweep=phase_diagram hydra.launcher.n_jobs=$GPUS
set -eu
DIR=${1:-multirun/phase_diagram_multi_gpu}
GPUS=${GPUS:-$(nvidia-smi -L | wc -l)}
shift || true
mkdir -p "$(dirname "$DIR")"
start=$(date +%s.%N)
for k in $(seq 0 $((GPUS - 1))); do
  CUDA_VISIBLE_DEVICES=$k python -m warp_dvm +sweep=phase_diagram sweep.mode=batched sweep.parts=$GPUS \
      sweep.part=$k run.device=cuda output.figures=false hydra.run.dir="$DIR/part$k" "$@" \
      > "$DIR.part$k.log" 2>&1 &
done
wait
end=$(date +%s.%N)
python -m warp_dvm.phase_diagram "$DIR"
python -c "import sys; print(f'{sys.argv[1]} GPU(s): {float(sys.argv[3]) - float(sys.argv[2]):.1f} s')" "$GPUS" "$start" "$end"
