#!/usr/bin/env bash
# The standalone filters' step (benchmarks/standalone_filter.py) of an earlier commit and of
# this tree, interleaved in one sitting, three rounds; needs a quiet machine (about a minute).
#     bash benchmarks/standalone_filter_ab.sh BASE_COMMIT OUT.jsonl
set -euo pipefail
cd "$(dirname "$0")/.."
source benchmarks/_worktree.sh
start_ab "$1" "$2"
for round in 1 2 3; do
    measure base "$round" standalone_filter.py
    measure head "$round" standalone_filter.py
done
cat "$out"
