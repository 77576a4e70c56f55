#!/usr/bin/env bash
# Everything to check and time on a GPU, in one go: the physics tests on CUDA, the scaling
# study with the batch and a few variants.
set -u
OUT=${OUT:-benchmarks/results}
t0=$(date +%s)
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/card.txt"
echo "== physics tests on CUDA"
WARP_DVM_TEST_DEVICE=cuda timeout 200 python -m pytest -q -p no:cacheprovider -x tests/test_light_strategy.py \
    tests/test_forces.py tests/test_dynamics.py tests/test_phase_diagram.py -k "not submitit and not batched_sweep" \
    2>&1 | tail -n 6 | tee "$OUT/tests_cuda.txt"
echo "== scaling ($(( $(date +%s) - t0 )) s in)"
timeout 240 python benchmarks/scaling.py --device cuda --out "$OUT" --seconds 1.0 ${SCALING_ARGS:---sizes 1e3,1e4,1e5,1e6,1e7,1e8 --batch --batch-sizes 1e3,1e4 --variants --variant-sizes 1e6 --variant-names default,no_graph,skin_0,skin_0.8,no_sort} \
    2>&1 | grep -v '^{' | tail -n 30
echo "== done in $(( $(date +%s) - t0 )) s"
