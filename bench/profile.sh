#!/usr/bin/env bash
# Where the wall time goes: a sampled profile (perf with the kernel's software clock, which
# works in a VM without hardware counters) of one of the benchmarks' workloads, printed flat by
# function. Instruction counts (bench/instructions.sh, callgrind) say how much work a path
# does; this says where it waits: a function whose share of the time is well above its share
# of the instructions runs at a low IPC (dependency chains, mispredicted branches, divisions).
#
# Usage: bench/profile.sh exact_fig6|symplectic_fig6|driven|frictionless [top]
#   exact_fig6, symplectic_fig6: 200 runs of Fig. 6 (examples/exact_fig6.rs)
#   driven, frictionless: one 11-node body, 2e6 steps (bench/one_body_*.toml through the CLI)
# The samples stay in target/profile/<workload>.data, for
#   perf annotate -i target/profile/<workload>.data --stdio -s '<symbol>'
# (with the software clock a sample lands on or just after the instruction that waited).
set -euo pipefail
cd "$(dirname "$0")/.."
what=${1:-}
top=${2:-20}
case "$what" in
    exact_fig6 | symplectic_fig6 | driven | frictionless) ;;
    *)
        echo "error: the workload must be one of exact_fig6, symplectic_fig6, driven, frictionless, got '${what}'" >&2
        echo "usage: bench/profile.sh exact_fig6|symplectic_fig6|driven|frictionless [top]" >&2
        exit 2
        ;;
esac
if ! [[ "$top" =~ ^[1-9][0-9]*$ ]]; then
    echo "error: top must be a whole number of at least 1, got '$top'" >&2
    exit 2
fi
if ! command -v perf >/dev/null; then
    echo "error: perf is not installed (Debian: apt-get install linux-perf)" >&2
    exit 1
fi
target=${CARGO_TARGET_DIR:-target}
mkdir -p "$target/profile"
data="$target/profile/$what.data"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
case "$what" in
    exact_fig6 | symplectic_fig6)
        cargo build --release -p larvamech --example exact_fig6 >&2
        cmd=("$target/release/examples/exact_fig6" 200 "${what%_fig6}")
        ;;
    *)
        cargo build --release --bin larvamech -p larvamech-cli >&2
        cmd=("$target/release/larvamech" run "bench/one_body_$what.toml" --out "$tmp/run" -q)
        ;;
esac
if ! perf record -e cpu-clock -F 20000 -o "$data" -- "${cmd[@]}" >/dev/null 2>"$tmp/log"; then
    cat "$tmp/log" >&2
    echo "error: perf record failed (a kernel.perf_event_paranoid above 2 forbids it: see /proc/sys/kernel/perf_event_paranoid)" >&2
    exit 1
fi
echo "# $what: share of the wall-time samples by function (perf, cpu-clock at 20 kHz)"
perf report -i "$data" --no-children --stdio -g none --percent-limit 0.5 2>/dev/null |
    grep -v '^#' | grep -v '^$' | head -n "$top" |
    sed -E 's/^ +([0-9.]+%) +[^ ]+ +[^ ]+ +\[[.k]\] /\1  /'
