# Sourced by the scripts that time an earlier commit beside this tree (against_first_version.sh,
# ab_cpu.sh), from the repository root: `checkout_worktree COMMIT NAME` puts COMMIT in a
# temporary `git worktree` at $tree (removed when the script exits); `warm_kernels` loads both
# trees' compiled kernels before anything is timed.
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
