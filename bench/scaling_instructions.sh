#!/usr/bin/env bash
# Instructions per node-step against the node count, one body and 64 bodies batched: the
# `scaling` bench group's workloads (`examples/paths.rs scaling|scaling_batched`, every node
# moving from the start), counted by valgrind's callgrind, so repeatable whatever else the
# machine does. Prints a Markdown table. Usage: bench/scaling_instructions.sh [N ...]
# (default: the bench's sizes; needs valgrind). Each figure is the difference of two whole
# runs, 1 000 and 3 000 steps, over the difference of their node-steps, so that the process's
# setup (a few hundred thousand instructions, as many as 20 000 node-steps at N = 11) cancels.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${CARGO_TARGET_DIR:-target}
cargo build --release -p larvamech --example paths >&2
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(5 11 21 32 33 51 101 201 501 1001)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Instructions of one run, and the node-steps it printed.
count() {
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$target/release/examples/paths" "$@" >"$tmp/out" 2>"$tmp/log"
    echo "$(grep -o 'refs: *[0-9,]*' "$tmp/log" | tr -d ', ' | cut -d: -f2) $(grep -o '[0-9]* node-steps' "$tmp/out" | cut -d' ' -f1)"
}
echo "| N | one body, instructions per node-step | batched (64 bodies), instructions per node-step |"
echo "|---|---|---|"
for n in "${sizes[@]}"; do
    read -r a1 b1 < <(count scaling 1000 "$n")
    read -r a2 b2 < <(count scaling 3000 "$n")
    read -r c1 d1 < <(count scaling_batched 1000 "$n")
    read -r c2 d2 < <(count scaling_batched 3000 "$n")
    awk -v n="$n" -v a1="$a1" -v b1="$b1" -v a2="$a2" -v b2="$b2" \
        -v c1="$c1" -v d1="$d1" -v c2="$c2" -v d2="$d2" \
        'BEGIN { printf "| %d | %.2f | %.2f |\n", n, (a2 - a1) / (b2 - b1), (c2 - c1) / (d2 - d1) }'
done
