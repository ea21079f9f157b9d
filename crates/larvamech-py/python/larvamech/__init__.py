"""larvamech: simulate how Drosophila larvae crawl (Ross, Lagogiannis & Webb), from Python.

The engine is the Rust library of the ``larvamech`` command line; configs, validation
messages, sweeps and their tables are the command line's own, so a result here equals the
command line's for the same config, bit for bit.

>>> import larvamech as lm
>>> m = lm.Model(nodes=11, zeta=0.0)
>>> r = lm.simulate(m, x0=[0.0] * 10 + [-2.0], t_end=10.0)
>>> r.x.shape
(1001, 11)

Entry points: :class:`Model`, :func:`load_config`, :func:`simulate`, :func:`modes`,
:func:`sweep`, :func:`to_csv`, :class:`ConfigError`, :class:`DivergenceError`, and the
Gymnasium environment in :mod:`larvamech.gym` (id ``"larvamech/Crawl-v0"``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from . import _larvamech
from ._errors import ConfigError, DivergenceError
from ._larvamech import Model, load_config

if TYPE_CHECKING:  # imported lazily at run time
    import pandas
    import xarray

__version__: str = _larvamech.__version__

__all__ = [
    "ConfigError",
    "DivergenceError",
    "Model",
    "SimulationResult",
    "load_config",
    "model_from_dict",
    "modes",
    "simulate",
    "sweep",
    "to_csv",
]


def model_from_dict(config: Mapping[str, Any]) -> Model:
    """A model from a config in the nested form of the TOML file (``{"body": {"nodes": 11}, ...}``).

    Its ``[initial]``, ``[control]``, ``[[drive]]`` and ``[run]`` tables become the defaults of
    :func:`simulate`, as for :func:`load_config`.
    """
    return _larvamech._model_from_dict(dict(config))


def _as_model(model: Model | Mapping[str, Any] | str | os.PathLike[str]) -> Model:
    if isinstance(model, Model):
        return model
    if isinstance(model, Mapping):
        return model_from_dict(model)
    if isinstance(model, (str, os.PathLike)):
        return load_config(model)
    raise TypeError(f"expected a Model, a config dict or the path of a TOML file, got {type(model).__name__}")


class SimulationResult:
    """The outcome of :func:`simulate`.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times.
    x, v : ndarray, shape (T, N)
        Displacements and velocities of every node at every sample.
    u : ndarray, shape (T, segments)
        Muscle tensions (clamped into ``[0, d]``) acting at every sample.
    summary : dict
        The document ``larvamech run`` writes as ``summary.json``: ``status`` (``"completed"``,
        ``"at_rest"``, ``"diverged"`` or ``"too_many_events"``), counts, final state, the
        energy ledger and the config as resolved.
    ledger : dict
        ``summary["energy"]``: kinetic, elastic, viscous, friction, muscle_work, drive_work,
        initial, residual and balance_error.
    status : str
        ``summary["status"]``.
    segments : list of (tail, head)
        The body's segments.
    """

    def __init__(self, raw: Mapping[str, Any]) -> None:
        self.t: np.ndarray = raw["t"]
        self.x: np.ndarray = raw["x"]
        self.v: np.ndarray = raw["v"]
        self.u: np.ndarray = raw["u"]
        self.summary_json: str = raw["summary_json"]
        self.summary: dict[str, Any] = json.loads(raw["summary_json"])
        self.segments: list[tuple[int, int]] = [tuple(s) for s in raw["segments"]]

    @property
    def ledger(self) -> dict[str, float]:
        return self.summary["energy"]

    @property
    def status(self) -> str:
        return self.summary["status"]

    @property
    def config(self) -> dict[str, Any]:
        """The config as resolved (every default written out)."""
        return self.summary["config"]

    def __getstate__(self) -> dict[str, Any]:
        return {
            "t": self.t, "x": self.x, "v": self.v, "u": self.u,
            "summary_json": self.summary_json, "segments": self.segments,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state)

    def __repr__(self) -> str:
        return (
            f"SimulationResult(status={self.status!r}, samples={len(self.t)}, "
            f"nodes={self.x.shape[1]}, t_end={self.summary['t_end']})"
        )

    def to_xarray(self) -> "xarray.Dataset":
        """A Dataset with ``x``, ``v`` (``time × node``) and ``u`` (``time × segment``); the
        config (dotted keys) and the summary's scalars are its attributes."""
        import xarray as xr

        attrs: dict[str, Any] = {}
        for key, value in _flatten(self.config).items():
            attrs[key] = _attr(value)
        for key in ("status", "scheme", "steps", "events", "movements", "centre_of_mass_displacement"):
            attrs[key] = _attr(self.summary[key])
        for key, value in self.ledger.items():
            attrs[f"energy.{key}"] = value
        n = self.x.shape[1]
        return xr.Dataset(
            {
                "x": (("time", "node"), self.x, {"long_name": "displacement"}),
                "v": (("time", "node"), self.v, {"long_name": "velocity"}),
                "u": (("time", "segment"), self.u, {"long_name": "muscle tension"}),
            },
            coords={
                "time": self.t,
                "node": np.arange(n),
                "segment": np.arange(self.u.shape[1]),
                "segment_tail": ("segment", np.array([s[0] for s in self.segments], dtype=np.int64)),
                "segment_head": ("segment", np.array([s[1] for s in self.segments], dtype=np.int64)),
            },
            attrs=attrs,
        )

    def to_pandas(self) -> "pandas.DataFrame":
        """A DataFrame indexed by ``t`` with columns ``x0..``, ``v0..`` (as ``trajectory.csv``)
        and ``u0..`` (as ``tensions.csv``)."""
        import pandas as pd

        n, s = self.x.shape[1], self.u.shape[1]
        columns: dict[str, np.ndarray] = {}
        columns.update({f"x{i}": self.x[:, i] for i in range(n)})
        columns.update({f"v{i}": self.v[:, i] for i in range(n)})
        columns.update({f"u{j}": self.u[:, j] for j in range(s)})
        return pd.DataFrame(columns, index=pd.Index(self.t, name="t"))


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, list) and v and all(isinstance(e, Mapping) for e in v):
            for i, e in enumerate(v):
                out.update(_flatten(e, f"{key}[{i}]."))
        else:
            out[key] = v
    return out


def _attr(v: Any) -> Any:
    # netCDF attributes: numbers, strings and 1-D arrays (no bools, no None).
    if isinstance(v, bool):
        return str(v).lower()
    if v is None:
        return ""
    if isinstance(v, list):
        return np.asarray(v)
    return v


def simulate(
    model: Model | Mapping[str, Any] | str | os.PathLike[str],
    x0: Sequence[float] | np.ndarray | None = None,
    v0: Sequence[float] | np.ndarray | None = None,
    control: str | Mapping[str, Any] | Callable[[float, np.ndarray, np.ndarray], Any] | None = None,
    drive: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
    scheme: Literal["euler", "symplectic", "exact"] | None = None,
    dt: float | None = None,
    t_end: float | None = None,
    record_every: int | None = None,
    *,
    stop_at_rest: bool | None = None,
    max_events: int | None = None,
    raise_on_divergence: bool = True,
) -> SimulationResult:
    """Runs ``model`` and returns its trajectory, summary and energy ledger.

    Every argument left ``None`` takes the model's config value (a model from
    :func:`load_config` carries its file's ``[initial]``, ``[control]``, ``[[drive]]`` and
    ``[run]``), whose defaults are the command line's: body at rest, no control, no drive,
    ``scheme="symplectic"``, ``dt=1e-3``, ``t_end=40``, ``record_every=10``.

    Parameters
    ----------
    model : Model, dict or path
        The body (a config dict or a TOML path is loaded first).
    x0, v0 : array of N floats
        Initial displacements and velocities (``initial.x``, ``initial.v``).
    control : "none", "feedback", dict, or callable
        ``"feedback"`` with ``beta`` from the config, a dict of ``[control]`` keys such as
        ``{"kind": "feedback", "beta": 0.105}``, or a Python callable ``(t, x, v) -> u``
        returning one raw tension per segment (clamped into ``[0, d]`` by the engine). The
        callable is the slow path: it is called once per step, with the GIL held.
    drive : dict or list of dicts
        ``[[drive]]`` entries: ``{"nodes": [...], "amplitude": F, "omega": w, "phase": p}``.
    scheme, dt, t_end, record_every, stop_at_rest, max_events
        The ``[run]`` keys.
    raise_on_divergence : bool
        If true (default), a run whose state stops being finite raises :class:`DivergenceError`
        (its ``.result`` holds the trajectory up to the last finite state); if false, the result
        is returned with ``status == "diverged"``.

    Raises
    ------
    ConfigError
        Any value the command line would refuse, with its message and ``.field``.
    DivergenceError
        See ``raise_on_divergence``.
    KeyboardInterrupt
        On Ctrl-C, within a few milliseconds of engine time.
    """
    raw = _larvamech._simulate(
        _as_model(model), x0, v0, control, drive, scheme, dt, t_end, record_every,
        stop_at_rest, max_events,
    )
    result = SimulationResult(raw)
    div = result.summary.get("divergence")
    if raise_on_divergence and div is not None:
        raise DivergenceError(div["message"], div["t"], div["node"], div["quantity"], result)
    return result


def modes(model: Model | Mapping[str, Any] | str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Normal modes of the body: ``(omega, shapes)``, angular frequencies ascending (zero modes
    included) and ``shapes[k]`` mode ``k`` over the N nodes (unit length, largest entry
    positive), as ``larvamech modes --json``."""
    return _larvamech._modes(_as_model(model))


def _frame(header: Sequence[str], kinds: Sequence[str], columns: Sequence[Sequence[Any]]) -> "pandas.DataFrame":
    import pandas as pd

    dtypes = {"int": np.int64, "float": np.float64, "bool": np.bool_, "str": object}
    return pd.DataFrame(
        {h: np.asarray(c, dtype=dtypes[k]) for h, k, c in zip(header, kinds, columns)},
        columns=list(header),
    )


def sweep(
    base: Mapping[str, Any] | str | os.PathLike[str],
    axes: Mapping[str, Any] | None = None,
    mode: Literal["grid", "zip"] | None = None,
    *,
    progress: bool = True,
    client: Any = None,
    chunk: int | None = None,
) -> "pandas.DataFrame":
    """Many runs of one base config, one row each: the table ``larvamech sweep`` writes as
    ``runs.csv``.

    Parameters
    ----------
    base : dict or path
        A config in the nested form of the TOML file, or the path of a TOML file (a sweep
        file's own ``[sweep]`` table is used when ``axes`` is ``None``).
    axes : dict
        Config paths as in ``larvamech sweep`` (``"damping.zeta"``, ``"friction.gamma_fb"``,
        ``"initial.x[10]"``) mapped to values: a list or array, or a range dict
        ``{"start": .., "stop": .., "num": .., "scale": "linear" | "log"}``.
    mode : "grid" or "zip"
        Every combination (first axis slowest; default) or the lists side by side.
    progress : bool
        Show a tqdm progress bar (notebook-aware) while running.
    client : dask.distributed.Client
        Run the chunks on this cluster's workers instead of this machine's cores; the table
        equals the local one byte for byte (see :func:`to_csv`).
    chunk : int
        Runs per chunk (default: the command line's chunk locally, an even split over the
        workers with a client).

    Every run is validated before any starts (a bad one raises :class:`ConfigError` naming the
    run and the field). Runs go through the batched engine on all cores with the GIL released;
    Ctrl-C raises ``KeyboardInterrupt`` between chunks.
    """
    plan = _larvamech._sweep_plan(base, None if axes is None else dict(axes), mode)
    if chunk is not None and (not isinstance(chunk, int) or isinstance(chunk, bool) or chunk < 1):
        raise ConfigError(f"chunk = {chunk!r} is not allowed: must be an integer >= 1", "chunk")
    if client is not None:
        from ._dask import run_on

        return run_on(client, plan, chunk, progress)
    n = len(plan)
    if chunk is None:
        chunk = 2 * 32 * (os.cpu_count() or 1)
    columns: list[list[Any]] = [[] for _ in plan.header]
    bar = _progress(n, progress)
    try:
        for a in range(0, n, chunk):
            part = plan.run(a, min(a + chunk, n))
            for col, new in zip(columns, part):
                col.extend(new)
            if bar is not None:
                bar.update(min(a + chunk, n) - a)
    finally:
        if bar is not None:
            bar.close()
    return _frame(plan.header, plan.kinds, columns)


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="run")


def to_csv(table: "pandas.DataFrame", path: str | os.PathLike[str] | None = None, *, overwrite: bool = False) -> str | None:
    """Writes a :func:`sweep` table as ``larvamech sweep`` writes ``runs.csv`` (the same bytes:
    the command line's number format, empty fields for NaN, ``true``/``false``).

    With ``path`` None, returns the text. Otherwise writes it atomically (a temporary file
    renamed into place) and refuses an existing file unless ``overwrite``.
    """
    header = [str(c) for c in table.columns]
    text = _larvamech._csv_text(header, [table[c].tolist() for c in table.columns])
    if path is None:
        return text
    path = os.fspath(path)
    if os.path.exists(path) and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it")
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
    os.replace(tmp, path)
    return None


# `larvamech/Crawl-v0` is registered by importing `larvamech.gym`; importing gymnasium takes
# about a second, so it is done here only when gymnasium is already loaded.
if "gymnasium" in __import__("sys").modules:
    from . import gym as _gym  # noqa: F401
