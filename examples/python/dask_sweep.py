"""A sweep on a Dask cluster (here a LocalCluster of two worker processes; pass a scheduler
address to use a real one), checked against the same sweep on this machine.

    pip install "./crates/larvamech-py" "dask[distributed]" pandas
    python examples/python/dask_sweep.py [tcp://scheduler:8786]
"""

import sys

import numpy as np
from dask.distributed import Client, LocalCluster

import larvamech as lm

base = {
    "friction": {"gamma": 0.9, "gamma_fb": 0.4, "gamma_ks": 0.1},
    "initial": {"x": [0.0] * 10 + [-2.0]},
    "run": {"t_end": 100.0, "stop_at_rest": True},
}
axes = {"damping.zeta": np.linspace(0.0, 2.0, 41), "friction.gamma_fb": [0.4, 0.7, 1.0]}

if __name__ == "__main__":
    if len(sys.argv) > 1:
        client = Client(sys.argv[1])
    else:
        client = Client(LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None))
    table = lm.sweep(base, axes, client=client, chunk=16)
    local = lm.sweep(base, axes, progress=False)
    assert lm.to_csv(table) == lm.to_csv(local), "the cluster's table differs from the local one"
    print(table.groupby("friction.gamma_fb")["movements"].describe())
    lm.to_csv(table, "dask_runs.csv", overwrite=True)
    print("wrote dask_runs.csv (the same bytes `larvamech sweep` writes)")
    client.close()
