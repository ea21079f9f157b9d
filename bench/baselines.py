"""Baselines for BENCHMARKS.md: the same symplectic-Euler step in NumPy (one body; many bodies
vectorised), and scipy.integrate.solve_ivp with event location on the same problem.

The problem is the one of crates/larvamech/benches/step.rs: an 11-node ring, frictionless,
zeta = 0.01, head pushed back by 2, dt = 1e-3. The friction table is evaluated anyway (with
gamma = 0 it returns 0), as the Rust step does, so the work per step is the same.
Prints one JSON object: seconds per step (one body), node-steps per second (many bodies), and
seconds per simulated time unit for solve_ivp.
"""

import json
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

N, DT, ZETA = 11, 1e-3, 0.01
GAMMA, GFB, GKS = 0.0, 0.9, 0.1


def friction(v, f):
    fs, bs, fk, bk = GFB * GAMMA, GAMMA, GFB * GKS * GAMMA, GKS * GAMMA
    rest = v == 0.0
    fwd = (v > 0) | (rest & (f > fs))
    back = ~fwd & ((v < 0) | (rest & (f < -bs)))
    stuck = ~fwd & ~back
    g = np.where(fwd, -fk, np.where(back, bk, -f))
    return g, stuck


def step(x, v):
    """One symplectic step with the stick rule, along the last axis (nodes)."""
    s = np.roll(x, -1, axis=-1) - x            # s_j = x_{j+1} - x_j, ring
    sd = np.roll(v, -1, axis=-1) - v
    t = s + 2 * ZETA * sd
    f = t - np.roll(t, 1, axis=-1)             # tail gets +T_j, head -T_j
    g, stuck = friction(v, f)
    a = np.where(stuck, 0.0, f + g)
    raw = v + DT * a
    stops = (GAMMA > 0) & (v != 0) & ((raw == 0) | ((raw > 0) != (v > 0)))
    v2 = np.where(stops, 0.0, raw)
    return x + DT * v2, v2


def start(bodies=None):
    shape = (N,) if bodies is None else (bodies, N)
    x = np.zeros(shape)
    x[..., -1] = -2.0
    return x, np.zeros(shape)


def best_of(fn, repeats=5):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def one_body(steps=20_000):
    def go():
        x, v = start()
        for _ in range(steps):
            x, v = step(x, v)
    return best_of(go) / steps


def many_bodies(bodies=512, steps=2_000):
    def go():
        x, v = start(bodies)
        for _ in range(steps):
            x, v = step(x, v)
    return bodies * N * steps / best_of(go, 3)


def scipy_events(t_end=20.0):
    # The linear ring as a first-order system, frictionless, with an event at every zero of the
    # tail's velocity (where the friction table would switch).
    d2 = 2 * np.eye(N) - np.roll(np.eye(N), 1, axis=1) - np.roll(np.eye(N), -1, axis=1)

    def rhs(_, y):
        x, v = y[:N], y[N:]
        return np.concatenate([v, -d2 @ x - 2 * ZETA * d2 @ v])

    def tail_stops(_, y):
        return y[N]

    x, v = start()
    y0 = np.concatenate([x, v])
    seconds = best_of(lambda: solve_ivp(rhs, (0, t_end), y0, events=tail_stops, rtol=1e-9, atol=1e-12), 3)
    return seconds / t_end


if __name__ == "__main__":
    out = {
        "numpy_one_body_seconds_per_step": one_body(),
        "numpy_batched_node_steps_per_second": many_bodies(),
        "scipy_solve_ivp_seconds_per_time_unit": scipy_events(),
        "numpy": np.__version__,
    }
    json.dump(out, sys.stdout)
    print()
