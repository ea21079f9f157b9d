#!/usr/bin/env bash
# Latencies of the AVX2 instructions on the compact one-body step's dependency chain, in cycles
# of this machine's clock as a dependent add chain measures it (BENCHMARKS.md, "What limits each
# path"; docs/benchmarks-history.md, "The compact one-body loop, session 14").
# Usage: bench/latency.sh   (needs a C compiler, x86-64 with AVX2)
set -euo pipefail
cd "$(dirname "$0")"
cc=${CC:-cc}
if ! command -v "$cc" >/dev/null; then
    echo "error: no C compiler ('$cc'); set CC" >&2
    exit 1
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$cc" -O2 -o "$tmp/latency" latency.c
"$tmp/latency"
