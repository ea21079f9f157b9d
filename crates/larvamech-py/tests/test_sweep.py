"""sweep against `larvamech sweep`: the same table, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest

import larvamech as lm
from conftest import EXAMPLES, run_cli

SWEEP = EXAMPLES / "sweep_damping_friction.toml"
X0 = [0.0] * 10 + [-2.0]


def _cli_table(cli, sweep_file, out):
    done = run_cli(cli, "sweep", str(sweep_file), "--out", str(out), "--quiet")
    assert done.returncode == 0, done.stderr
    return (out / "runs.csv").read_bytes()


def test_a_sweep_file_gives_the_clis_runs_csv(cli, tmp_path):
    expected = _cli_table(cli, SWEEP, tmp_path / "cli")
    df = lm.sweep(SWEEP, progress=False)
    assert len(df) == 41 * 2
    assert lm.to_csv(df).encode() == expected
    lm.to_csv(df, tmp_path / "runs.csv")
    assert (tmp_path / "runs.csv").read_bytes() == expected
    with pytest.raises(FileExistsError):
        lm.to_csv(df, tmp_path / "runs.csv")


def test_a_dict_base_with_array_axes_equals_the_cli(cli, tmp_path):
    zetas = np.array([0.0, 0.05, 0.25, 1.5])
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(
        f"[initial]\nx = {X0!r}\n[friction]\ngamma_fb = 0.4\n[run]\nt_end = 30.0\nstop_at_rest = true\n"
        "[control]\nkind = \"feedback\"\nbeta = 0.05\nd = 0.1\n"
        "[sweep]\nmode = \"zip\"\n"
        f"\"damping.zeta\" = [{', '.join(repr(float(z)) for z in zetas)}]\n"
        f"\"body.topology\" = [\"ring\", \"open\", \"ring\", \"rigid\"]\n"
    )
    expected = _cli_table(cli, sweep_file, tmp_path / "cli")
    base = {
        "initial": {"x": X0},
        "friction": {"gamma_fb": 0.4},
        "run": {"t_end": 30.0, "stop_at_rest": True},
        "control": {"kind": "feedback", "beta": 0.05, "d": 0.1},
    }
    df = lm.sweep(base, {"damping.zeta": zetas, "body.topology": ["ring", "open", "ring", "rigid"]},
                  mode="zip", progress=False)
    assert lm.to_csv(df).encode() == expected


def test_columns_and_dtypes():
    df = lm.sweep({"initial": {"x": X0}, "run": {"t_end": 5.0}},
                  {"damping.zeta": [0.0, 0.5], "run.record_every": [10, 20]}, progress=False)
    assert list(df.columns[:3]) == ["run", "damping.zeta", "run.record_every"]
    assert df["run"].tolist() == [0, 1, 2, 3]
    assert df["damping.zeta"].tolist() == [0.0, 0.0, 0.5, 0.5]
    assert df["run.record_every"].tolist() == [10, 20, 10, 20]
    assert df["run"].dtype == np.int64 and df["run.record_every"].dtype == np.int64
    assert df["steps"].dtype == np.int64 and df["movements"].dtype == np.int64
    assert df["diverged"].dtype == np.bool_ and df["status"].tolist() == ["completed"] * 4
    assert df["kinetic"].dtype == np.float64
    assert df["divergence_time"].isna().all()


def test_grid_rows_are_the_single_runs():
    # Each row is the run simulate() does with the same config.
    df = lm.sweep({"initial": {"x": X0}, "run": {"t_end": 8.0}},
                  {"friction.gamma_fb": [0.4, 0.9], "damping.zeta": [0.0, 0.1, 0.2]}, progress=False)
    for row in df.itertuples(index=False):
        m = lm.Model(gamma_fb=row[1], zeta=row[2])
        r = lm.simulate(m, x0=X0, t_end=8.0)
        assert r.summary["movements"] == row.movements
        assert r.ledger["kinetic"] == row.kinetic
        assert r.summary["centre_of_mass_displacement"] == row.centre_of_mass_displacement


def test_a_bad_run_is_reported_before_any_runs():
    with pytest.raises(lm.ConfigError, match="in run 1 of the sweep") as info:
        lm.sweep({}, {"friction.gamma_ks": [0.5, 1.5]}, progress=False)
    assert info.value.field == "friction.gamma_ks"
