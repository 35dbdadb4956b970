#!/usr/bin/env bash
# The standalone filter's step (benchmarks/standalone_filter.py) of an earlier commit and of
# this tree, interleaved in one sitting, three rounds; needs a quiet machine (about a minute).
#     bash benchmarks/standalone_filter_ab.sh BASE_COMMIT OUT.jsonl
set -euo pipefail
cd "$(dirname "$0")/.."
source benchmarks/_worktree.sh
out=$(realpath -m "$2")
checkout_worktree "$1" base
: > "$out"
for round in 1 2 3; do
    for name in base head; do
        root=$here
        [ "$name" = base ] && root=$tree
        (cd "$root" && PYTHONPATH="$root" python "$here/benchmarks/standalone_filter.py" |
            sed "s/^{/{\"name\": \"$name\", \"commit\": \"$(git -C "$root" rev-parse --short HEAD)\", \"round\": $round, \"load\": $(cut -d' ' -f1 /proc/loadavg), /" >> "$out")
    done
done
cat "$out"
