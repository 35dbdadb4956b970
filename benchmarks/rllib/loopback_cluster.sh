#!/usr/bin/env bash
# The loopback cluster of docs/rllib.md: a Ray head (no CPUs for tasks) and one worker node
# (2 CPUs) started as separate processes inside a network namespace that has only `lo`, then
# `multiseek train-rllib --address` placing its env runners on the worker, Ray's own node and
# actor listings while it trains, and every Ray process stopped afterwards.
#
#   unshare -n bash benchmarks/rllib/loopback_cluster.sh OUT_JSON     (as root; `unshare -rn`
#                                                                     for a user, not tried)
#
# Needs `ray` and `multiseek` on PATH with ray[default] (for `ray list`). `ray stop` stops the
# Ray processes of this machine by name: run it where no other Ray cluster lives.
set -euo pipefail
OUT=${1:?usage: loopback_cluster.sh OUT_JSON}
PORT=6391
ip link set lo up
echo "### network: $(ip -brief addr | tr -s ' ')"
ray start --head --node-ip-address=127.0.0.1 --port="$PORT" --num-cpus=0 \
    --dashboard-host=127.0.0.1 --disable-usage-stats
ray start --address="127.0.0.1:$PORT" --node-ip-address=127.0.0.1 --num-cpus=2 \
    --disable-usage-stats
export RAY_ADDRESS="127.0.0.1:$PORT"
trap 'ray stop >/dev/null 2>&1 || true' EXIT
echo "### ray list nodes"
ray list nodes
rm -f "$OUT"
multiseek train-rllib --address "127.0.0.1:$PORT" --env-runners 2 --iterations 3 \
    --n-particles 500 --batch 1000 --minibatch 250 --epochs 2 --json "$OUT" --no-progress &
TRAIN=$!
until [ -s "$OUT" ] || ! kill -0 "$TRAIN" 2>/dev/null; do sleep 2; done  # first iteration done
echo "### ray list actors (while training)"
ray list actors --filter "state=ALIVE"
echo "### ray status (while training)"
ray status
wait "$TRAIN"
echo "### listening TCP sockets"
ss -ltn | awk 'NR > 1 {print $4}' | sort -u | tr '\n' ' '
echo
ray stop
trap - EXIT
sleep 3
echo "### Ray processes left: $(pgrep -c -f 'ray::|raylet|gcs_server' || true)"
