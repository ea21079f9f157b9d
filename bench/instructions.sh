#!/usr/bin/env bash
# Instruction counts per step, repeatable whatever else the machine does (valgrind callgrind).
# Usage: bench/instructions.sh   (needs valgrind)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --bin larvamech -p larvamech-cli >&2
cargo build --release -p larvamech --example batch >&2
# Cargo's target directory: where CARGO_TARGET_DIR puts it, if set.
target=${CARGO_TARGET_DIR:-target}
tmp=$(mktemp -d)
count() { valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$@" >/dev/null 2>"$tmp/log"; grep -o 'refs: *[0-9,]*' "$tmp/log" | tr -d ', ' | cut -d: -f2; }
one=$(count "$target/release/larvamech" run bench/one_body_frictionless.toml --out "$tmp/run" -q)
driven=$(count "$target/release/larvamech" run bench/one_body_driven.toml --out "$tmp/driven" -q)
batch=$(count "$target/release/examples/batch")
echo "one body, N = 11, 2e6 steps: $one instructions, $((one / 2000000)) per step"
echo "one driven body, N = 11, 2e6 steps: $driven instructions, $((driven / 2000000)) per step"
echo "batched, 64 bodies x 60000 steps, N = 11: $batch instructions, $((batch / 3840000)) per body-step"
rm -rf "$tmp"
