#!/usr/bin/env bash
# The criterion suite of this tree against the same suite at an older commit, in one run, with
# the two interleaved so that whatever else the machine does falls on both alike.
#
# Usage: bench/compare.sh <old-rev> [<new-rev>]   (e.g. bench/compare.sh 93ebc9a)
#
# Each commit is exported with `git archive` into target/compare/<rev>/src (no worktree is
# registered) and built there with its own Cargo.lock and its own bench file; without <new-rev>
# the new side is this tree as it stands. ROUNDS (default 2) rounds; each runs every benchmark group (one_body, batched, exact) old then new,
# the next round new then old, and so on. Prints, per benchmark, both means (over the rounds) and
# new/old: below 1 the new tree is faster. Criterion's output goes to target/compare/criterion.
# MEASURE (seconds per benchmark, default 5) and WARMUP (default 1) set criterion's times;
# FILTER (a criterion regex, e.g. '^one_body/symplectic_steps/(51|101)$') runs only the matching
# benchmarks, as one group. NEW_BENCH=1 builds the old commit with this tree's bench file
# (benchmarks added since, on the old code; the library's API must not have changed in between).
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?usage: bench/compare.sh <old-rev> [<new-rev>]}
new_rev=${2:-}
rounds=${ROUNDS:-2}
measure=${MEASURE:-5}
warmup=${WARMUP:-1}
root=$PWD
out=$root/target/compare/criterion
# Exports commit $1 into target/compare/<short>/src (once) and prints that directory.
export_rev() {
    local full short dir
    full=$(git rev-parse --verify "$1^{commit}")
    short=$(git rev-parse --short "$full")
    dir=$root/target/compare/$short
    if [ ! -f "$dir/src/Cargo.toml" ]; then
        rm -rf "$dir/src"
        mkdir -p "$dir/src"
        git archive "$full" | tar -x -C "$dir/src"
    fi
    echo "$dir"
}
base=$(export_rev "$rev")
short=$(basename "$base")
bench_file=crates/larvamech/benches/step.rs
if [ -n "${NEW_BENCH:-}" ]; then
    cp "$bench_file" "$base/src/$bench_file"
else
    git show "$(git rev-parse --verify "$rev^{commit}"):$bench_file" > "$base/src/$bench_file"
fi

# The path of the bench executable cargo builds (from its JSON messages).
bench_exe() {
    python3 -c '
import json, sys
for line in sys.stdin:
    try:
        m = json.loads(line)
    except ValueError:
        continue
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "step":
        print(m["executable"])
'
}
echo "building $short (old) ..." >&2
old=$(cd "$base/src" && CARGO_TARGET_DIR=$base/target cargo bench -p larvamech --bench step \
    --no-run --locked --message-format=json 2>/dev/null | bench_exe)
if [ -n "$new_rev" ]; then
    nbase=$(export_rev "$new_rev")
    new_name=$(basename "$nbase")
    echo "building $new_name (new) ..." >&2
    new=$(cd "$nbase/src" && CARGO_TARGET_DIR=$nbase/target cargo bench -p larvamech --bench step \
        --no-run --locked --message-format=json 2>/dev/null | bench_exe)
else
    new_name="this tree"
    echo "building this tree (new) ..." >&2
    new=$(cargo bench -p larvamech --bench step --no-run --message-format=json 2>/dev/null | bench_exe)
fi
[ -x "$old" ] && [ -x "$new" ] || { echo "build failed (old: '$old', new: '$new')" >&2; exit 1; }

rm -rf "$out"
run_side() { # side round filter
    # Criterion writes under CRITERION_HOME; each side and round gets its own.
    CRITERION_HOME=$out/$1-r$2 "$([ "$1" = old ] && echo "$old" || echo "$new")" \
        --bench "$3" --warm-up-time "$warmup" --measurement-time "$measure" >&2
}
if [ -n "${FILTER:-}" ]; then
    groups=("$FILTER")
else
    groups=("^one_body/" "^batched/" "^exact/")
fi
for r in $(seq 1 "$rounds"); do
    for g in "${groups[@]}"; do
        if [ $((r % 2)) = 1 ]; then
            order="old new"
        else
            order="new old"
        fi
        for side in $order; do
            echo "round $r, $g, $side" >&2
            run_side "$side" "$r" "$g"
        done
    done
done

python3 - "$out" "$rounds" "$short" "$new_name" <<'PY'
import json, pathlib, sys
out, rounds, short, new_name = pathlib.Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
def means(side):
    """Benchmark id -> list of mean times (ns per iteration), one per round."""
    found = {}
    for r in range(1, rounds + 1):
        for est in sorted((out / f"{side}-r{r}").glob("**/new/estimates.json")):
            bench = "/".join(est.relative_to(out / f"{side}-r{r}").parts[:-2])
            found.setdefault(bench, []).append(json.loads(est.read_text())["mean"]["point_estimate"])
    return found
old, new = means("old"), means("new")
print(f"| benchmark | {short}, ms per iteration | {new_name}, ms per iteration | new / old | per round |")
print("|---|---|---|---|---|")
for bench in sorted(set(old) & set(new)):
    o, n = old[bench], new[bench]
    per_round = ", ".join(f"{b / a:.3f}" for a, b in zip(o, n))
    mo, mn = sum(o) / len(o), sum(n) / len(n)
    print(f"| {bench} | {mo * 1e-6:.3f} | {mn * 1e-6:.3f} | {mn / mo:.3f} | {per_round} |")
for bench in sorted(set(old) ^ set(new)):
    print(f"| {bench} | only in {short if bench in old else new_name} | | | |")
PY
