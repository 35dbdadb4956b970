#!/usr/bin/env bash
# The least CPU time per step (benchmarks/cpu_min.py: the PettingZoo env, and the batched core at
# B = 256) of an earlier commit and of this tree, interleaved in one sitting, four rounds: the
# gain of a change, measured where the machine's noise is smallest. Needs a quiet machine;
# about 2 minutes on 2 cores.
#     bash benchmarks/ab_cpu.sh BASE_COMMIT OUT.jsonl
set -euo pipefail
cd "$(dirname "$0")/.."
source benchmarks/_worktree.sh
start_ab "$1" "$2"
warm_kernels
for round in 1 2 3 4; do
    for name in base head; do
        for mode in single batched; do
            measure "$name" "$round" cpu_min.py "$mode"
        done
    done
done
cat "$out"
