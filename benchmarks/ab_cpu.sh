#!/usr/bin/env bash
# The least CPU time per step (benchmarks/cpu_min.py: the PettingZoo env, and the batched core at
# B = 256) of an earlier commit and of this tree, interleaved in one sitting, four rounds: the
# gain of a change, measured where the machine's noise is smallest. Needs a quiet machine;
# about 2 minutes on 2 cores.
#     bash benchmarks/ab_cpu.sh BASE_COMMIT OUT.jsonl
set -euo pipefail
cd "$(dirname "$0")/.."
source benchmarks/_worktree.sh
out=$(realpath -m "$2")
checkout_worktree "$1" base
: > "$out"
warm_kernels
for round in 1 2 3 4; do
    for name in base head; do
        root=$here
        [ "$name" = base ] && root=$tree
        for mode in single batched; do
            (cd "$root" && PYTHONPATH="$root" python "$here/benchmarks/cpu_min.py" $mode |
                sed "s/^{/{\"name\": \"$name\", \"commit\": \"$(git -C "$root" rev-parse --short HEAD)\", \"round\": $round, \"mode\": \"$mode\", \"load\": $(cut -d' ' -f1 /proc/loadavg), /" >> "$out")
        done
    done
done
cat "$out"
