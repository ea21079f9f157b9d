"""Fig. 4A of Ross, Lagogiannis & Webb: the passive wave after the head segment is compressed.

    pip install ./crates/larvamech-py matplotlib
    python examples/python/fig4a.py [out.png]

Draws every node's displacement against time (the body is the config file's, so this is the
run `larvamech run examples/fig4a_passive_wave.toml` makes).
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import larvamech as lm  # noqa: E402

here = pathlib.Path(__file__).resolve().parent
model = lm.load_config(here.parent / "fig4a_passive_wave.toml")
r = lm.simulate(model)

fig, ax = plt.subplots(figsize=(7, 4))
for i in range(model.nodes):
    ax.plot(r.t, r.x[:, i] + i, lw=1, color="tab:blue")
ax.set_xlabel("time (t_c)")
ax.set_ylabel("node i: displacement x_i + i")
ax.set_title(f"passive wave, N = {model.nodes}: {r.summary['movements']} movements, "
             f"centre of mass {r.summary['centre_of_mass_displacement']:+.3f}")
out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "fig4a.png")
fig.tight_layout()
fig.savefig(out, dpi=120)
print(f"wrote {out}")
