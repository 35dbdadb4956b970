#!/bin/bash
# Instructions per env-step under valgrind (callgrind), a load-independent measure of the
# Python and numpy call overhead. valgrind has no AVX-512, so numpy runs its AVX2 loops here
# (atan2 in float32 falls back to glibc's scalar atan2f): compute-heavy parts are overstated.
#   benchmarks/instructions.sh TREE single        # PettingZoo env
#   benchmarks/instructions.sh TREE batched 16    # batched core, per env-step
TREE=$1; MODE=${2:-single}; B=${3:-1}; K=30
PY=$(python -c "import sys; print(sys.executable)")
HERE=$(cd "$(dirname "$0")" && pwd)
run() {
  NPY_DISABLE_CPU_FEATURES="AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR AVX512_KNL AVX512_KNM" \
  MULTISEEK_THREADS=1 PYTHONPATH=$TREE valgrind --tool=callgrind --callgrind-out-file=/dev/null \
    "$PY" "$HERE/steps.py" "$MODE" "$1" "$B" 2>&1 | grep Collected | awk '{print $4}'
}
a=$(run 0); b=$(run $K)
echo "$TREE $MODE B=$B: $(( (b - a) / K / B )) instructions per env-step"
