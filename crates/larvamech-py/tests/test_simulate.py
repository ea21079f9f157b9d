"""simulate, load_config and modes against the command line and against closed forms."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

import larvamech as lm
from conftest import EXAMPLES, run_cli

FIG6 = EXAMPLES / "fig6_positive_feedback.toml"
FIG4A = EXAMPLES / "fig4a_passive_wave.toml"


@pytest.mark.parametrize("config", [FIG4A, FIG6], ids=["fig4a", "fig6"])
def test_equals_the_cli_run_bit_for_bit(cli, tmp_path, config):
    out = tmp_path / "out"
    done = run_cli(cli, "run", str(config), "--out", str(out), "--quiet")
    assert done.returncode == 0, done.stderr
    r = lm.simulate(lm.load_config(config))
    with np.load(out / "trajectory.npz") as npz:
        for name in "txvu":
            expected = npz[name]
            got = getattr(r, name)
            assert got.shape == expected.shape
            # To the last bit: compare the bytes, not within a tolerance.
            assert got.tobytes() == expected.tobytes(), name
    assert r.summary == json.loads((out / "summary.json").read_text())


def test_shapes_and_dtypes():
    m = lm.Model(nodes=7, topology="open")
    r = lm.simulate(m, x0=[0.0] * 6 + [-1.0], t_end=1.0, record_every=5)
    samples = 1000 // 5 + 1
    assert r.t.shape == (samples,) and r.t.dtype == np.float64
    assert r.x.shape == (samples, 7) and r.x.dtype == np.float64
    assert r.v.shape == (samples, 7) and r.v.dtype == np.float64
    assert r.u.shape == (samples, 6) and r.u.dtype == np.float64
    assert r.t[0] == 0.0 and r.t[-1] == pytest.approx(1.0, abs=1e-12)
    assert set(r.ledger) >= {"kinetic", "elastic", "viscous", "friction", "muscle_work", "initial"}
    assert r.status == "completed"
    ds = r.to_xarray()
    assert ds["x"].dims == ("time", "node") and ds["u"].dims == ("time", "segment")
    assert ds.attrs["body.nodes"] == 7 and ds.attrs["body.topology"] == "open"
    df = r.to_pandas()
    assert list(df.columns[:2]) == ["x0", "x1"] and df.shape == (samples, 7 + 7 + 6)
    assert df.index.name == "t"


def test_energy_ledger_balances_and_frictionless_momentum_is_conserved():
    # No friction, no damping, no muscles: K + U is conserved up to the integrator, and the
    # total momentum (unit masses) is exactly that of the start (internal forces only).
    # The ring: every node moves on its own (the rigid link would tie v[0] to v[10]).
    m = lm.Model(nodes=11, topology="ring", gamma=0.0, zeta=0.0)
    v0 = np.linspace(-0.3, 0.5, 11)
    r = lm.simulate(m, x0=[0.0] * 10 + [-1.0], v0=v0, t_end=5.0)
    assert r.ledger["balance_error"] < 1e-3
    assert np.allclose(r.v.sum(axis=1), v0.sum(), rtol=0, atol=1e-12)
    assert r.summary["centre_of_mass_displacement"] == pytest.approx(v0.mean() * 5.0, rel=1e-9)


def test_modes_equal_the_cli_and_the_closed_form(cli):
    # A free ring of N unit masses and unit springs: omega_k = 2 sin(pi k / N), each twice.
    omega, shapes = lm.modes(lm.Model(nodes=11, topology="ring"))
    k = np.arange(11)
    expected = np.sort(2 * np.abs(np.sin(np.pi * k / 11)))
    assert np.allclose(omega, expected, atol=1e-12)
    assert shapes.shape == (11, 11)
    done = run_cli(cli, "modes", "--nodes", "11", "--topology", "ring", "--json")
    doc = json.loads(done.stdout)
    assert omega.tolist() == doc["omega"] and shapes.tolist() == doc["shapes"]


def _feedback(beta, segments):
    tail = np.array([s[0] for s in segments])
    head = np.array([s[1] for s in segments])
    return lambda t, x, v: -beta * (v[head] - v[tail])


def test_python_callable_equals_the_builtin_feedback():
    m = lm.load_config(FIG6)
    builtin = lm.simulate(m, t_end=20.0)
    slow = lm.simulate(m, control=_feedback(0.105, m.segments), t_end=20.0)
    for name in "xvu":
        assert getattr(slow, name).tobytes() == getattr(builtin, name).tobytes(), name
    assert slow.summary["movements"] == builtin.summary["movements"] > 11


def test_callable_errors_are_raised():
    m = lm.Model()

    def boom(t, x, v):
        raise RuntimeError("from the controller")

    with pytest.raises(RuntimeError, match="from the controller"):
        lm.simulate(m, control=boom, t_end=1.0)
    with pytest.raises(ValueError, match="3 tensions"):
        lm.simulate(m, control=lambda t, x, v: [0.0, 0.0, 0.0], t_end=1.0)


def test_divergence_raises_with_time_and_node():
    # Positive feedback above the critical gain, with no saturation, grows without bound.
    m = lm.Model(gamma=0.0, zeta=0.0)
    x0 = [0.0] * 10 + [-2.0]
    with pytest.raises(lm.DivergenceError) as info:
        lm.simulate(m, x0=x0, control={"kind": "feedback", "beta": 5.0}, t_end=2000.0, record_every=1000)
    e = info.value
    assert 0 < e.time < 2000 and 0 <= e.node < 11 and e.quantity in ("x", "v")
    assert "diverged" in str(e) and e.result.status == "diverged"
    r = lm.simulate(m, x0=x0, control={"kind": "feedback", "beta": 5.0}, t_end=2000.0,
                    record_every=1000, raise_on_divergence=False)
    assert r.status == "diverged" and np.isfinite(r.x).all()


def test_ctrl_c_interrupts_a_long_run_promptly():
    m = lm.Model()
    # Python's own Ctrl-C handler, whatever the test was started under: a shell starts a
    # background job with SIGINT ignored, and Python then installs no handler, so Ctrl-C could
    # not interrupt anything (seen when CI ran as `.ci/run &`).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    # The signal comes from another process, as a user's Ctrl-C does (a Python thread would need
    # the GIL to send it).
    killer = subprocess.Popen(["sh", "-c", f"sleep 0.5; kill -INT {os.getpid()}"])
    start = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            # Minutes of engine time if it were not interrupted.
            lm.simulate(m, x0=[0.0] * 10 + [-2.0], t_end=3e6, dt=1e-3, record_every=100_000_000)
    finally:
        killer.wait()
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - start < 10.0
