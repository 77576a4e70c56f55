#!/usr/bin/env bash
# Everything to check and time on a GPU, in one go: the physics tests on CUDA, where each
# kernel's time goes (benchmarks/kernel_times.py), and the scaling study with the batch and a
# few variants. TESTS, CASES (kernel-time cases; none = skip), PERFS (engine settings to time
# kernel by kernel, e.g. "default budget_cap=3") and SCALING_ARGS narrow it to a short visit.
set -u
OUT=${OUT:-outputs/benchmarks}
t0=$(date +%s)
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/card.txt"
echo "== physics tests on CUDA"
# shellcheck disable=SC2086
WARP_DVM_TEST_DEVICE=cuda timeout 200 python -m pytest -q -p no:cacheprovider -x \
    ${TESTS:-tests/test_light_strategy.py tests/test_forces.py tests/test_dynamics.py tests/test_phase_diagram.py} \
    -k "not submitit and not batched_sweep" 2>&1 | tail -n 6 | tee "$OUT/tests_cuda.txt"
echo "== kernel times ($(( $(date +%s) - t0 )) s in)"
CASES=${CASES:-1e6:layer,1e6:spread,1e4:layer,batch1e4}
for perf in ${PERFS:-default}; do
    [ "$CASES" = none ] && break
    [ "$perf" = default ] && perf=""
    timeout 100 python benchmarks/kernel_times.py --out "$OUT" --steps "${STEPS:-1000}" --cases "$CASES" \
        ${perf:+--perf $perf} 2>&1 | grep -v '^{'
done
echo "== scaling ($(( $(date +%s) - t0 )) s in)"
# shellcheck disable=SC2086
timeout 240 python benchmarks/scaling.py --device cuda --out "$OUT" --seconds 1.0 ${SCALING_ARGS:---sizes 1e3,1e4,1e5,1e6,1e7,1e8 --batch --batch-sizes 1e3,1e4 --variants --variant-sizes 1e6 --variant-names default,no_graph,skin_0,skin_0.8,no_sort,cap_3,cap_4} \
    2>&1 | grep -v '^{' | tail -n 30
echo "== done in $(( $(date +%s) - t0 )) s"
