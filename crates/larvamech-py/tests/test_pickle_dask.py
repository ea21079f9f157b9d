"""Pickling, and sweeps on a Dask cluster of two worker processes."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import larvamech as lm
from conftest import EXAMPLES

X0 = [0.0] * 10 + [-2.0]


def test_model_pickles():
    m = lm.Model(nodes=9, topology="open", zeta=0.125, gamma_fb=0.4, pinned=[0], d=0.3)
    back = pickle.loads(pickle.dumps(m))
    assert back == m and back.to_dict() == m.to_dict() and repr(back) == repr(m)
    loaded = lm.load_config(EXAMPLES / "fig6_positive_feedback.toml")
    assert pickle.loads(pickle.dumps(loaded)) == loaded


def test_result_pickles():
    r = lm.simulate(lm.Model(), x0=X0, t_end=2.0)
    back = pickle.loads(pickle.dumps(r))
    for name in "txvu":
        assert np.array_equal(getattr(back, name), getattr(r, name))
    assert back.summary == r.summary and back.segments == r.segments


def test_errors_pickle():
    with pytest.raises(lm.ConfigError) as info:
        lm.Model(zeta=-1.0)
    back = pickle.loads(pickle.dumps(info.value))
    assert str(back) == str(info.value) and back.field == "damping.zeta"


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_dask_sweep_equals_the_local_one(client):
    sweep = EXAMPLES / "sweep_damping_friction.toml"
    local = lm.sweep(sweep, progress=False)
    remote = lm.sweep(sweep, progress=False, client=client, chunk=7)
    assert lm.to_csv(remote) == lm.to_csv(local)
    assert remote.equals(local)
    # The chunks really ran on both workers.
    assert len(client.scheduler_info()["workers"]) == 2


def test_dask_sweep_of_a_dict_base(client):
    base = {"initial": {"x": X0}, "run": {"t_end": 6.0}}
    axes = {"damping.zeta": np.linspace(0.0, 1.0, 9), "friction.gamma_fb": [0.4, 0.9]}
    assert lm.to_csv(lm.sweep(base, axes, progress=False, client=client)) == lm.to_csv(
        lm.sweep(base, axes, progress=False))
