# Sourced by the scripts that time an earlier commit beside this tree (against_first_version.sh,
# ab_cpu.sh, standalone_filter_ab.sh), from the repository root: `checkout_worktree COMMIT NAME`
# puts COMMIT in a temporary `git worktree` at $tree (removed when the script exits);
# `warm_kernels` loads both trees' compiled kernels before anything is timed; `start_ab` and
# `measure` (below) run one benchmark script on either tree into a JSON-lines file.
here=$PWD
checkout_worktree() {
    tree=$(mktemp -d)/$2
    git worktree add --detach "$tree" "$1" > /dev/null
    trap 'git -C "$here" worktree remove --force "$tree"' EXIT
}
warm_kernels() {
    for root in "$tree" "$here"; do
        (cd "$root" && PYTHONPATH="$root" python -m multiseek.cli bench --episodes 2 > /dev/null)
    done
}
# `start_ab BASE_COMMIT OUT`: BASE_COMMIT checked out as the tree "base", OUT (a JSON-lines
# file, emptied) in $out and $measured, for `measure`.
start_ab() {
    out=$(realpath -m "$2")
    measured=$out
    checkout_worktree "$1" base
    : > "$out"
}
# `measure NAME ROUND SCRIPT [ARGS...]`: this tree's benchmarks/SCRIPT run on the tree NAME
# ("head": this one; any other name: the worktree) with its package on PYTHONPATH; its JSON
# line, tagged with the name, commit, round, arguments and load average, appended to the
# JSON-lines file $measured.
measure() {
    local name=$1 round=$2 script=$3 root=$tree
    shift 3
    [ "$name" = head ] && root=$here
    (cd "$root" && PYTHONPATH="$root" python "$here/benchmarks/$script" "$@" |
        sed "s/^{/{\"name\": \"$name\", \"commit\": \"$(git -C "$root" rev-parse --short HEAD)\", \"round\": $round, \"args\": \"$*\", \"load\": $(cut -d' ' -f1 \/proc\/loadavg), /" >> "$measured")
}
