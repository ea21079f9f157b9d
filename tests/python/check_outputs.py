"""Interop check: the files of `larvamech run` load with pandas and numpy as documented.

Usage: python tests/python/check_outputs.py PATH/TO/larvamech
"""

import json
import pathlib
import subprocess
import sys
import tempfile

import numpy as np
import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main(binary: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        config = (ROOT / "examples" / "fig6_positive_feedback.toml").read_text()
        config = config.replace("t_end = 60.0", "t_end = 5.0")
        (tmp / "fig6.toml").write_text(config)
        out = tmp / "out"
        subprocess.run([binary, "run", str(tmp / "fig6.toml"), "--out", str(out), "--quiet"], check=True)

        summary = json.loads((out / "summary.json").read_text())
        n = summary["config"]["body"]["nodes"]
        # A ring has a segment per node; the rigid and open bodies one fewer (docs/model.md §1).
        topology = summary["config"]["body"]["topology"]
        segments = n if topology in ("ring", "ring-passive-link") else n - 1
        samples = summary["samples"]

        frame = pd.read_csv(out / "trajectory.csv")
        expected = ["t"] + [f"x{i}" for i in range(n)] + [f"v{i}" for i in range(n)]
        assert list(frame.columns) == expected, list(frame.columns)
        assert len(frame) == samples, (len(frame), samples)

        data = np.load(out / "trajectory.npz")
        assert set(data.files) == {"t", "x", "v", "u"}, data.files
        assert data["t"].shape == (samples,)
        assert data["x"].shape == (samples, n)
        assert data["v"].shape == (samples, n)
        assert data["u"].shape == (samples, segments), (data["u"].shape, topology)
        np.testing.assert_array_equal(data["x"], frame[[f"x{i}" for i in range(n)]].to_numpy())
        np.testing.assert_array_equal(data["x"][-1], np.array(summary["x_final"]))
        assert (data["u"] >= 0).all() and (data["u"] <= 0.1).all(), "tensions lie in [0, d]"

        tensions = pd.read_csv(out / "tensions.csv")
        np.testing.assert_array_equal(tensions[[f"u{j}" for j in range(segments)]].to_numpy(), data["u"])

        # A sweep's table, as CSV and as Parquet.
        sweep = (ROOT / "examples" / "sweep_damping_friction.toml").read_text()
        sweep = sweep.replace("num = 41", "num = 5").replace("t_end = 100.0", "t_end = 10.0")
        (tmp / "sweep.toml").write_text(sweep)
        subprocess.run([binary, "sweep", str(tmp / "sweep.toml"), "--out", str(tmp / "sweep"), "--quiet"], check=True)
        runs = pd.read_csv(tmp / "sweep" / "runs.csv")
        table = pd.read_parquet(tmp / "sweep" / "runs.parquet")
        assert len(runs) == len(table) == 10, (len(runs), len(table))
        assert list(runs.columns) == list(table.columns)
        assert list(table["run"]) == list(range(10))
        np.testing.assert_array_equal(runs["balance_error"].to_numpy(), table["balance_error"].to_numpy())
        assert table["diverged"].dtype == bool
    print("python interop: 2 passed, 0 failed")


if __name__ == "__main__":
    main(sys.argv[1])
