"""Every bad input raises ConfigError (a ValueError) naming the field, as the command line does."""

from __future__ import annotations

import pytest

import larvamech as lm
from conftest import run_cli

X0 = [0.0] * 10 + [-2.0]


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: lm.Model(nodes=1), "body.nodes"),
        (lambda: lm.Model(nodes="eleven"), "body.nodes"),
        (lambda: lm.Model(topology="rnig"), "body.topology"),
        (lambda: lm.Model(pinned=[11]), "body.pinned[0]"),
        (lambda: lm.Model(zeta=-1.0), "damping.zeta"),
        (lambda: lm.Model(zeta=float("nan")), "damping.zeta"),
        (lambda: lm.Model(gamma=-0.5), "friction.gamma"),
        (lambda: lm.Model(gamma_fb=0.0), "friction.gamma_fb"),
        (lambda: lm.Model(gamma_ks=2.0), "friction.gamma_ks"),
        (lambda: lm.Model(d=-1.0), "control.d"),
        (lambda: lm.simulate(lm.Model(), dt=0.0), "run.dt"),
        (lambda: lm.simulate(lm.Model(), t_end=-1.0), "run.t_end"),
        (lambda: lm.simulate(lm.Model(), record_every=0), "run.record_every"),
        (lambda: lm.simulate(lm.Model(), scheme="rk4"), "run.scheme"),
        (lambda: lm.simulate(lm.Model(), x0=[0.0] * 3), "initial.x"),
        (lambda: lm.simulate(lm.Model(), x0=X0[:3] + [float("inf")] + X0[4:]), "initial.x[3]"),
        (lambda: lm.simulate(lm.Model(), control="feedback"), "control.kind"),
        (lambda: lm.simulate(lm.Model(), control="pid"), "control.kind"),
        (lambda: lm.simulate(lm.Model(), control={"kind": "feedback", "beta": -1.0}), "control.beta"),
        (lambda: lm.simulate(lm.Model(), control=42), "control"),
        (lambda: lm.simulate(lm.Model(), drive={"nodes": [0], "amplitude": 1.0, "omega": float("inf")}), "drive[0].omega"),
        (lambda: lm.simulate(lm.Model(), drive={"nodes": [99], "amplitude": 1.0, "omega": 1.0}), "drive[0].nodes"),
        (lambda: lm.model_from_dict({"damping": {"zet": 1.0}}), "damping.zet"),
        (lambda: lm.model_from_dict({"body": {"nodes": object()}}), "body.nodes"),
        (lambda: lm.sweep({"initial": {"x": X0}}, {"damping.zeta": [0.0, -1.0]}, progress=False), "damping.zeta"),
        (lambda: lm.sweep({}, {"damping.zeta": []}, progress=False), "sweep"),
        (lambda: lm.sweep({}, {"damping.zeta": [0.0, 1.0], "friction.gamma": [0.5]}, mode="zip", progress=False), "sweep"),
        (lambda: lm.sweep({}, {"damping.zeta": [0.0]}, mode="spiral", progress=False), "sweep"),
        (lambda: lm.sweep({}, {"damping.zeta": [0.0]}, chunk=0, progress=False), "chunk"),
    ],
)
def test_bad_input_names_the_field(call, field):
    with pytest.raises(lm.ConfigError) as info:
        call()
    assert isinstance(info.value, ValueError)
    assert info.value.field == field, str(info.value)
    assert field.split("[")[0].split(".")[-1] in str(info.value) or field in str(info.value)


def test_messages_are_the_clis(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[friction]\ngamma_fb = 0.0\n")
    done = run_cli(cli, "run", str(bad), "--out", str(tmp_path / "out"))
    assert done.returncode == 2
    with pytest.raises(lm.ConfigError) as info:
        lm.load_config(bad)
    assert info.value.field == "friction.gamma_fb"
    # The CLI prints the same first line (then miette's source excerpt).
    assert str(info.value) in done.stderr
    assert f"{bad}:2:12: friction.gamma_fb = 0 is not allowed" in str(info.value)


def test_unknown_key_in_a_file_is_named(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[damping]\nzet = 0.5\n")
    with pytest.raises(lm.ConfigError) as info:
        lm.load_config(bad)
    assert info.value.field == "damping.zet"
    assert "unknown field `zet`" in str(info.value)
    done = run_cli(cli, "run", str(bad), "--out", str(tmp_path / "out"))
    assert str(info.value) in done.stderr
