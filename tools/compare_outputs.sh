#!/usr/bin/env bash
# Are the CLI's outputs byte-identical at two commits? Builds `larvamech` at OLD and NEW (each
# exported with `git archive` under target/compare-outputs/, one shared target dir), runs
# `reproduce` (defaults) and every bundled example of NEW with each binary, and prints `diff -r`
# of the two output trees. Reports differ in their timings at least.
#
# Usage: tools/compare_outputs.sh OLD NEW      (e.g. tools/compare_outputs.sh 93ebc9a 001a1d1)
set -euo pipefail
cd "$(dirname "$0")/.."
old=${1:?usage: tools/compare_outputs.sh OLD NEW}
new=${2:?usage: tools/compare_outputs.sh OLD NEW}
root=$PWD/target/compare-outputs
export CARGO_TARGET_DIR=$root/target
for rev in "$old" "$new"; do
  src=$root/src-$rev
  if [ ! -f "$src/Cargo.toml" ]; then
    mkdir -p "$src"
    git archive "$rev" | tar -x -C "$src"
  fi
  (cd "$src" && cargo build --release --locked -p larvamech-cli -q)
  cp "$CARGO_TARGET_DIR/release/larvamech" "$root/larvamech-$rev"
done
for rev in "$old" "$new"; do
  out=$root/out-$rev
  rm -rf "$out"
  mkdir -p "$out"
  "$root/larvamech-$rev" reproduce --out "$out/reproduce" -q
  for example in "$root/src-$new"/examples/*.toml; do
    name=$(basename "$example" .toml)
    case $name in
      sweep_*) "$root/larvamech-$rev" sweep "$example" --out "$out/$name" -q ;;
      *) "$root/larvamech-$rev" run "$example" --out "$out/$name" -q ;;
    esac
  done
done
diff -r "$root/out-$old" "$root/out-$new" || true
