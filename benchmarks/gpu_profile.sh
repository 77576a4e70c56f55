#!/usr/bin/env bash
# A short GPU visit: the CUDA force and batch checks, where each kernel's time goes, and the
# engine variants that trade list builds against query reach.
set -u
OUT=${OUT:-benchmarks/results}
t0=$(date +%s)
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/card.txt"
echo "== force and batch checks on CUDA"
WARP_DVM_TEST_DEVICE=cuda timeout 150 python -m pytest -q -p no:cacheprovider -x tests/test_forces.py \
    tests/test_phase_diagram.py -k "not submitit and not batched_sweep" 2>&1 | tail -n 4 | tee "$OUT/tests_cuda.txt"
echo "== kernel times ($(( $(date +%s) - t0 )) s in)"
for perf in ${PERFS:-default}; do  # PERFS: e.g. "default budget_cap=3"
    [ "$perf" = default ] && perf=""
    timeout 100 python benchmarks/kernel_times.py --out "$OUT" --steps ${STEPS:-1000} ${CASES:+--cases $CASES} \
        ${perf:+--perf $perf} 2>&1 | grep -v '^{'
done
echo "== scaling and variants ($(( $(date +%s) - t0 )) s in)"
timeout ${SCALING_LIMIT:-200} python benchmarks/scaling.py --device cuda --out "$OUT" --seconds 0.8 ${SCALING_ARGS:---sizes 1e4,1e6 --batch --batch-sizes 1e4 --variants --variant-sizes 1e6 --variant-names default,no_graph,skin_0,skin_0.2,cap_3,cap_4,graph_200,sort_500} \
    2>&1 | grep -v '^{' | tail -n 20
echo "== done in $(( $(date +%s) - t0 )) s"
