#!/usr/bin/env bash
# One GPU visit: the physics tests on CUDA, then the scaling study with the engine variants
# and the batch. Everything lands in $OUT (default benchmarks/results); a short table last.
set -u
OUT=${OUT:-benchmarks/results}
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/card.txt"
echo "== physics tests on CUDA"
WARP_DVM_TEST_DEVICE=cuda timeout ${TEST_TIMEOUT:-240} python -m pytest -q -p no:cacheprovider \
    tests/test_light_strategy.py tests/test_forces.py tests/test_dynamics.py ${TEST_ARGS:-} 2>&1 | tail -n 15 | tee "$OUT/tests_cuda.txt"
echo "== scaling"
timeout ${BENCH_TIMEOUT:-300} python benchmarks/scaling.py --device cuda --out "$OUT" ${BENCH_ARGS:---variants --batch} 2>&1 \
    | grep -v '^{' | tail -n 40
