#!/usr/bin/env python3
"""Compares two digests of `exact_stress ... digest` run for run, for a change of method in the
exact scheme that moves last digits (docs/exact-integrator.md): every run must keep its
termination, event count, movement counts and every other integer except `steps` (the number of
spans, which a span-length rule changes), and every number must agree to a relative `--tol`
(default 1e-9) of the larger magnitude (with an absolute floor of `--floor`, default 1e-12, for
numbers that are rounding noise around zero, such as a resting node's drift). The ledger's
`residual` and `balance_error` are rounding by construction: they are not compared, but the worst
balance error of each side is printed.

    python3 tools/compare_exact_digests.py OLD NEW [--tol 1e-9] [--floor 1e-12]

Exit code 0 when every run agrees, 1 otherwise (each disagreeing run is printed).
"""

import argparse
import re
import sys

TOKEN = re.compile(r"-?(?:\d+\.\d*|\d+)(?:e-?\d+)?|inf|NaN|[A-Za-z_][A-Za-z_0-9]*|\S")
NUMBER = re.compile(r"-?(?:\d+\.\d*|\d+)(?:e-?\d+)?$")
SKIPPED = {"steps", "residual", "balance_error"}


def tokens(line):
    """The line's tokens, each with the field it belongs to (the last `name:` before it)."""
    out, field, words = [], None, TOKEN.findall(line)
    for i, w in enumerate(words):
        if i + 1 < len(words) and words[i + 1] == ":" and re.match(r"[A-Za-z_]", w):
            field = w
        out.append((field, w))
    return out


def runs(path):
    with open(path) as f:
        return [line.rstrip("\n") for line in f if line.startswith("case ")]


def balance(line):
    m = re.search(r"balance_error: ([^ ,}]+)", line)
    return float(m.group(1)) if m else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--floor", type=float, default=1e-12)
    args = ap.parse_args()
    old, new = runs(args.old), runs(args.new)
    if len(old) != len(new):
        print(f"different numbers of runs: {len(old)} and {len(new)}")
        return 1
    bad, worst, worst_at = 0, 0.0, None
    ledger = [0.0, 0.0]
    for a, b in zip(old, new):
        ledger[0] = max(ledger[0], balance(a))
        ledger[1] = max(ledger[1], balance(b))
        ta, tb = tokens(a), tokens(b)
        problem = None
        if len(ta) != len(tb):
            problem = "different shapes"
        else:
            for (field, x), (_, y) in zip(ta, tb):
                if field in SKIPPED:
                    continue
                if NUMBER.match(x) and NUMBER.match(y):
                    integral = not any(c in x + y for c in ".e")
                    if integral:
                        if x != y:
                            problem = f"{field}: {x} != {y}"
                            break
                        continue
                    u, v = float(x), float(y)
                    d = abs(u - v)
                    if d <= args.floor:
                        continue
                    rel = d / max(abs(u), abs(v))
                    if rel > worst:
                        worst, worst_at = rel, (a.split(":")[0], field, x, y)
                    if rel > args.tol:
                        problem = f"{field}: {x} vs {y} (relative {rel:.2e})"
                        break
                elif x != y:
                    problem = f"{field}: {x} != {y}"
                    break
        if problem:
            bad += 1
            print(f"{a.split(':')[0]}: {problem}")
    print(
        f"{len(old)} runs, {bad} disagree; worst relative difference {worst:.2e}"
        + (f" ({worst_at[0]}, {worst_at[1]}: {worst_at[2]} vs {worst_at[3]})" if worst_at else "")
        + f"; worst balance error {ledger[0]:.2e} -> {ledger[1]:.2e}"
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
