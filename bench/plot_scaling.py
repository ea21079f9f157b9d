"""The log-log plot of BENCHMARKS.md: cost per step against node count, from criterion's
`scaling` group (one body and 64 bodies batched on one core, N = 5 to 1001).

Usage: python bench/plot_scaling.py [OUT.svg]   (after `cargo bench -p larvamech --bench step --
scaling`, or bench/run.sh; default OUT is bench/scaling.svg)
"""

import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
CRIT = ROOT / "target" / "criterion" / "scaling"
STEPS = 2_000  # steps per iteration of the `scaling` group (benches/step.rs)
BODIES = 64


def mean_ns(name: str, n: int) -> float:
    est = json.loads((CRIT / name / str(n) / "new" / "estimates.json").read_text())
    return est["mean"]["point_estimate"]


def main(out: pathlib.Path) -> None:
    sizes = sorted(int(p.name) for p in (CRIT / "one_body").iterdir() if p.name.isdigit())
    if not sizes:
        sys.exit(f"no criterion results under {CRIT}: run the `scaling` benchmarks first")
    one = [mean_ns("one_body", n) / STEPS for n in sizes]
    batched = [mean_ns("batched_64", n) / (STEPS * BODIES) for n in sizes]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.loglog(sizes, one, "o-", label="one body")
    ax.loglog(sizes, batched, "s-", label=f"{BODIES} bodies batched, per body")
    # Linear cost for reference, through the one-body point at the largest N.
    ax.loglog(sizes, [one[-1] * n / sizes[-1] for n in sizes], ":", color="grey", label="∝ N")
    ax.set_xlabel("nodes N")
    ax.set_ylabel("ns per step (one core)")
    ax.set_title("Cost of a symplectic step against body length")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    tmp = out.with_suffix(".tmp.svg")
    # A fixed hash salt and no date: the same numbers give the same file.
    fig.savefig(tmp, metadata={"Date": None}, format="svg")
    tmp.replace(out)
    print(f"wrote {out}")
    for n, a, b in zip(sizes, one, batched):
        print(f"N = {n:5d}: one body {a:9.1f} ns/step ({a / n:5.2f} per node), batched {b:9.1f} ns/step per body")


if __name__ == "__main__":
    plt.rcParams["svg.hashsalt"] = "larvamech"
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "bench" / "scaling.svg")
