#!/usr/bin/env bash
# Speed against the first version (commit da30a06, the main of the issues' "measured on main
# today") on this machine, in one sitting: the two trees interleaved, three rounds, each round
# `multiseek bench --repeats 3 --peer` and the least CPU time per step (benchmarks/cpu_min.py)
# of each tree. Needs pyfebol==0.5.4 and a quiet machine; about 2 minutes on 2 cores.
#     bash benchmarks/against_first_version.sh [OUT_DIR]   (default benchmarks/results/first_version)
set -euo pipefail
cd "$(dirname "$0")/.."
source benchmarks/_worktree.sh
out=$(realpath -m "${1:-benchmarks/results/first_version}")
mkdir -p "$out"
checkout_worktree da30a06 first_version
measured="$out/cpu_min.jsonl"
: > "$measured"
: > "$out/sitting.log"
run() {  # run NAME TREE ROUND
    local name=$1 root=$2 round=$3
    echo "$(date -u +%FT%TZ) round $round $name load $(cut -d' ' -f1-3 /proc/loadavg)" >> "$out/sitting.log"
    (cd "$root" && PYTHONPATH="$root" python -m multiseek.cli bench --repeats 3 --peer \
        --json "$out/${name}_$round.json" > /dev/null)
    measure "$name" "$round" cpu_min.py single
}
warm_kernels
for round in 1 2 3; do
    run first_version "$tree" "$round"
    run head "$here" "$round"
done
python benchmarks/readme_tables.py first_version "$out"
