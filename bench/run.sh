#!/usr/bin/env bash
# Runs the Rust benchmarks, the NumPy/SciPy baselines and a plain C loop of the same step in one
# go and prints the ratios that BENCHMARKS.md reports. Usage: bench/run.sh   (needs Python 3 with
# pip; makes target/bench-venv; the C baseline needs a C compiler `cc`, and is skipped with a
# note without one)
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/bench-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check numpy scipy matplotlib
cargo bench -p larvamech --bench step -- --warm-up-time 1 --measurement-time 5 >&2
# The plain C loop (bench/baseline.c), built here with the system compiler.
rm -f target/bench-c.json
if command -v cc >/dev/null && cc -O3 -march=native -o target/bench-baseline bench/baseline.c -lm; then
    target/bench-baseline > target/bench-c.json
else
    echo "note: no C compiler (cc) that builds bench/baseline.c with -O3 -march=native: the plain C baseline is skipped" >&2
fi
# NumPy is measured with OpenBLAS's default kernels (see the env notes in BENCHMARKS.md).
env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$venv/bin/python" bench/baselines.py > target/bench-baselines.json
"$venv/bin/python" - <<'PY'
import json, pathlib
crit = pathlib.Path("target/criterion")
def ns_per_iter(group, name, param):
    est = json.loads((crit / group / name / str(param) / "new" / "estimates.json").read_text())
    return est["mean"]["point_estimate"]
base = json.loads(pathlib.Path("target/bench-baselines.json").read_text())
c_path = pathlib.Path("target/bench-c.json")
c = json.loads(c_path.read_text()) if c_path.exists() else None
def against_c(key, ours, per_step=True):
    """The baseline and ratio cells for the plain C loop (C time / ours, or ours / C rate)."""
    if c is None:
        return "plain C skipped (no cc) | "
    if per_step:
        return f"plain C {c[key]:.1f} | {c[key] / ours:.2f}x"
    return f"plain C {c[key]:.3g} | {ours / c[key]:.2f}x"
STEPS = 20_000
one = ns_per_iter("one_body", "symplectic_steps", 11) / STEPS
print("| measure | larvamech | baseline | ratio |")
print("|---|---|---|---|")
np_one = base["numpy_one_body_seconds_per_step"] * 1e9
print(f"| one body, N = 11, ns per step | {one:.1f} | NumPy {np_one:.0f} | {np_one / one:.0f}x |")
print(f"| one body, N = 11, ns per step | {one:.1f} | {against_c('plain_ns_per_step', one)} |")
driven = ns_per_iter("one_body", "driven_steps", 11) / STEPS
print(f"| one body, N = 11, driven (friction, F cos ωt on the tail), ns per step | {driven:.1f} | {against_c('driven_ns_per_step', driven)} |")
friction = ns_per_iter("one_body", "friction_steps", 11) / STEPS
print(f"| one body, N = 11, the same body undriven, ns per step | {friction:.1f} | | |")
pinned = ns_per_iter("one_body", "pinned_steps", 11) / STEPS
print(f"| one body, N = 11, middle node pinned, ns per step | {pinned:.1f} | | |")
crawl = ns_per_iter("one_body", "crawling_steps", 11) / STEPS
print(f"| one body, N = 11, crawling (Fig. 6: friction, feedback), ns per step | {crawl:.1f} | | |")
ivp = base["scipy_solve_ivp_seconds_per_time_unit"] * 1e9
ours_per_unit = one * 1000  # dt = 1e-3
print(f"| one body, ns per simulated time unit | {ours_per_unit:.0f} | solve_ivp (events) {ivp:.0f} | {ivp / ours_per_unit:.0f}x |")
for n in [5, 11, 21, 51, 101]:
    t = ns_per_iter("one_body", "symplectic_steps", n) / STEPS
    print(f"| one body, N = {n}, ns per step | {t:.1f} | | |")
nb = base["numpy_batched_node_steps_per_second"]
for n, b in [(11, 8), (11, 64), (11, 512), (5, 64), (21, 64), (51, 64), (101, 64)]:
    t = ns_per_iter("batched", f"node_steps_one_core_n{n}", b) * 1e-9
    rate = STEPS * n * b / t
    extra = f"NumPy (512 bodies) {nb:.3g} | {rate / nb:.1f}x" if (n, b) == (11, 512) else " | "
    print(f"| batched, one core, N = {n}, {b} bodies, node-steps/s | {rate:.3g} | {extra} |")
t = ns_per_iter("batched", "crawling_one_core_n11", 512) * 1e-9
print(f"| batched, one core, N = 11, 512 bodies crawling (Fig. 6), node-steps/s | {STEPS * 11 * 512 / t:.3g} | | |")
t = ns_per_iter("batched", "driven_one_core_n11", 512) * 1e-9
rate = STEPS * 11 * 512 / t
print(f"| batched, one core, N = 11, 512 driven bodies (ζ, ω, φ per body), node-steps/s | {rate:.3g} | {against_c('batch_driven_node_steps_per_second', rate, False)} |")
t = ns_per_iter("batched", "node_steps_all_cores_n11", 512) * 1e-9
rate = STEPS * 11 * 512 / t
print(f"| batched, all cores, N = 11, 512 bodies, node-steps/s | {rate:.3g} | NumPy (512 bodies, one core) {nb:.3g} | {rate / nb:.1f}x |")
print()
print("| whole run | exact, µs | symplectic dt = 1e-3, µs | symplectic / exact |")
print("|---|---|---|---|")
for case in ["fig4a_gfb0.9_to_rest", "fig4a_gfb0.4_to_rest", "fig6_40_time_units"]:
    e = ns_per_iter("exact", "exact", case) * 1e-3
    f = ns_per_iter("exact", "symplectic_dt1e-3", case) * 1e-3
    print(f"| {case} | {e:.0f} | {f:.0f} | {f / e:.1f}x |")
print()
print("| N | one body, ns per step | one body, ns per node-step | batched (64 bodies, one core), node-steps/s |")
print("|---|---|---|---|")
SCALING = 2_000
for n in [5, 11, 21, 32, 33, 51, 101, 201, 501, 1001]:
    one = ns_per_iter("scaling", "one_body", n) / SCALING
    rate = SCALING * 64 * n / (ns_per_iter("scaling", "batched_64", n) * 1e-9)
    print(f"| {n} | {one:.1f} | {one / n:.2f} | {rate:.3g} |")
PY
# The log-log plot of the scaling table (BENCHMARKS.md shows it).
"$venv/bin/python" bench/plot_scaling.py bench/scaling.svg >&2
