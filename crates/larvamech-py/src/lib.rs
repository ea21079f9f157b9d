//! `larvamech._larvamech`: the Rust extension behind the `larvamech` Python package.
//!
//! Nothing here is physics or config logic of its own. A Python model, a `simulate` call and a
//! sweep are turned into the command line's config document (`larvamech_cli::config::Config`)
//! and resolved by the same code as `larvamech run` / `larvamech sweep`, so that values,
//! validation messages and table rows are those of the command line. The pure-Python layer
//! (`python/larvamech/`) wraps these functions in documented, typed entry points.

use larvamech::{
    ControlLaw, Controller, Model, Observer, RunResult, RunSettings, Simulation, State,
    Termination, Trajectory,
};
use larvamech_cli::config::{Config, ConfigError as CliConfigError, Resolved};
use larvamech_cli::output::number;
use larvamech_cli::sweep_cmd::Sweep;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::Path;
use std::sync::Mutex;

// ---------------------------------------------------------------------------------------------
// Errors

/// `larvamech.ConfigError(message, field)` (defined in Python, a `ValueError`).
fn config_error(py: Python<'_>, message: String, field: Option<String>) -> PyErr {
    let make = || -> PyResult<PyErr> {
        let cls = py.import("larvamech._errors")?.getattr("ConfigError")?;
        Ok(PyErr::from_value(
            cls.call1((message.clone(), field.clone()))?,
        ))
    };
    make().unwrap_or_else(|e| e)
}

/// A miette report from the CLI crate as a `ConfigError`: the message is the report's chain
/// (context first), the field is the CLI `ConfigError`'s config path where one is in the chain.
fn report_error(py: Python<'_>, report: &miette::Report, fallback: Option<String>) -> PyErr {
    let mut field = None;
    let mut parts: Vec<String> = Vec::new();
    for e in report.chain() {
        if let Some(c) = e.downcast_ref::<CliConfigError>() {
            field = field.or(c.field().map(String::from));
        }
        let text = e.to_string();
        // Documents that are not files are named "" in messages: drop the empty prefix.
        parts.push(text.strip_prefix(": ").unwrap_or(&text).to_string());
    }
    config_error(py, parts.join(": "), field.or(fallback))
}

// ---------------------------------------------------------------------------------------------
// Python values <-> TOML values (the config document's own types)

fn to_toml(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
    let py = obj.py();
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                config_error(
                    py,
                    format!(
                        "{path}: the key {} is not allowed: keys must be strings",
                        k.repr().map(|r| r.to_string()).unwrap_or_default()
                    ),
                    Some(path.to_string()),
                )
            })?;
            let sub = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            t.insert(key, to_toml(&v, &sub)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return obj.extract::<i64>().map(toml::Value::Integer).map_err(|_| {
            config_error(
                py,
                format!("{path} = {obj} is not allowed: an integer must fit in 64 bits"),
                Some(path.to_string()),
            )
        });
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            items.push(to_toml(&item?, &format!("{path}[{i}]"))?);
        }
        return Ok(toml::Value::Array(items));
    }
    // numpy arrays and scalars: their Python equivalents.
    if obj.hasattr("tolist")? {
        let plain = obj.call_method0("tolist")?;
        if !plain.is(obj) {
            return to_toml(&plain, path);
        }
    }
    if let Ok(i) = obj.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = obj.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    let type_name = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default();
    Err(config_error(
        py,
        format!(
            "{path} = {} is not allowed: expected a number, a string, a boolean, a list or a dict (got {type_name})",
            obj.repr()?
        ),
        Some(path.to_string()),
    ))
}

fn from_toml<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => PyString::new(py, s).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => PyFloat::new(py, *f).into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        toml::Value::Array(a) => {
            let list = PyList::empty(py);
            for item in a {
                list.append(from_toml(py, item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, item) in t {
                d.set_item(k, from_toml(py, item)?)?;
            }
            d.into_any()
        }
    })
}

/// A config document as the CLI's `Config`, with serde's path to a bad key as the field.
fn config_from_table(py: Python<'_>, table: toml::Table) -> PyResult<Config> {
    serde_path_to_error::deserialize::<_, Config>(toml::Value::Table(table)).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = inner.message().trim_end().to_string();
        let field = (path != ".").then_some(path);
        let message = match &field {
            Some(f) => format!("{f}: {message}"),
            None => message,
        };
        config_error(py, message, field)
    })
}

fn config_to_table(config: &Config) -> toml::Table {
    match toml::Value::try_from(config) {
        Ok(toml::Value::Table(t)) => t,
        // A `Config` always serializes to a table (it is a struct of tables).
        other => unreachable!("a config serialized to {other:?}"),
    }
}

/// Resolves a config that is not a file (messages carry no file name).
fn resolve(py: Python<'_>, config: Config) -> PyResult<Resolved> {
    config
        .resolve(Path::new(""), "")
        .map_err(|r| report_error(py, &r, None))
}

/// Sets `table[a][b]... = value`, creating tables on the way.
fn set(table: &mut toml::Table, path: &[&str], value: toml::Value) {
    if path.len() == 1 {
        table.insert(path[0].to_string(), value);
        return;
    }
    let child = table
        .entry(path[0].to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if !child.is_table() {
        *child = toml::Value::Table(toml::Table::new());
    }
    if let toml::Value::Table(t) = child {
        set(t, &path[1..], value);
    }
}

// ---------------------------------------------------------------------------------------------
// Model

/// A body: its config document (as in a TOML file, every default written out) and the library
/// model it resolves to.
#[pyclass(module = "larvamech._larvamech", name = "Model", frozen)]
struct PyModel {
    config: Config,
    model: Model,
}

impl PyModel {
    fn from_config(py: Python<'_>, config: Config) -> PyResult<PyModel> {
        let r = resolve(py, config)?;
        Ok(PyModel {
            config: r.config,
            model: r.model,
        })
    }
}

#[pymethods]
impl PyModel {
    #[new]
    #[pyo3(signature = (nodes=None, topology=None, zeta=None, gamma=None, gamma_fb=None, gamma_ks=None, pinned=None, d=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        nodes: Option<&Bound<'_, PyAny>>,
        topology: Option<&Bound<'_, PyAny>>,
        zeta: Option<&Bound<'_, PyAny>>,
        gamma: Option<&Bound<'_, PyAny>>,
        gamma_fb: Option<&Bound<'_, PyAny>>,
        gamma_ks: Option<&Bound<'_, PyAny>>,
        pinned: Option<&Bound<'_, PyAny>>,
        d: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyModel> {
        let mut t = toml::Table::new();
        for (path, value) in [
            (["body", "nodes"], nodes),
            (["body", "topology"], topology),
            (["body", "pinned"], pinned),
            (["damping", "zeta"], zeta),
            (["friction", "gamma"], gamma),
            (["friction", "gamma_fb"], gamma_fb),
            (["friction", "gamma_ks"], gamma_ks),
            (["control", "d"], d),
        ] {
            if let Some(v) = value {
                set(&mut t, &path, to_toml(v, &path.join("."))?);
            }
        }
        PyModel::from_config(py, config_from_table(py, t)?)
    }

    /// The config document (nested dicts, as in the TOML file).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_toml(py, &toml::Value::Table(config_to_table(&self.config)))
    }

    /// The config document as TOML text (`larvamech run` reads it).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.config).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Node count `N`.
    #[getter]
    fn nodes(&self) -> usize {
        self.model.nodes()
    }

    /// `ring`, `ring-passive-link`, `rigid` or `open`.
    #[getter]
    fn topology(&self) -> String {
        self.config.body.topology.to_string()
    }

    /// Segments as `(tail, head)` node pairs, in order.
    #[getter]
    fn segments(&self) -> Vec<(usize, usize)> {
        self.model
            .segments()
            .iter()
            .map(|s| (s.tail, s.head))
            .collect()
    }

    /// Pinned nodes.
    #[getter]
    fn pinned(&self) -> Vec<usize> {
        self.config.body.pinned.clone()
    }

    /// The muscle tension limit `d` (`inf` for none).
    #[getter]
    fn d(&self) -> f64 {
        self.model.params().muscle_limit
    }

    /// The damping ratio `ζ`.
    #[getter]
    fn zeta(&self) -> f64 {
        self.model.params().zeta
    }

    /// Static friction against backward motion `γ`.
    #[getter]
    fn gamma(&self) -> f64 {
        self.model.params().friction.gamma
    }

    /// Forward/backward friction ratio `γ_fb`.
    #[getter]
    fn gamma_fb(&self) -> f64 {
        self.model.params().friction.gamma_fb
    }

    /// Kinetic/static friction ratio `γ_ks`.
    #[getter]
    fn gamma_ks(&self) -> f64 {
        self.model.params().friction.gamma_ks
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyModel>()
            .map(|o| o.get().config == self.config)
            .unwrap_or(false)
    }

    fn __hash__(&self) -> u64 {
        // Equal models have equal TOML text.
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        toml::to_string(&self.config)
            .unwrap_or_default()
            .hash(&mut h);
        h.finish()
    }

    fn __repr__(&self) -> String {
        let p = self.model.params();
        format!(
            "Model(nodes={}, topology={:?}, zeta={}, gamma={}, gamma_fb={}, gamma_ks={}, pinned={:?}, d={})",
            self.model.nodes(),
            self.config.body.topology.to_string(),
            py_float(p.zeta),
            py_float(p.friction.gamma),
            py_float(p.friction.gamma_fb),
            py_float(p.friction.gamma_ks),
            self.config.body.pinned,
            py_float(p.muscle_limit),
        )
    }

    /// Pickles as its TOML text.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let py = slf.py();
        let f = py
            .import("larvamech._larvamech")?
            .getattr("_model_from_toml")?;
        Ok((f, (slf.get().to_toml()?,)))
    }
}

fn py_float(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{v:?}")
    }
}

/// A model from a config document's TOML text (the inverse of `Model.to_toml`).
#[pyfunction]
fn _model_from_toml(py: Python<'_>, text: &str) -> PyResult<PyModel> {
    let table: toml::Table =
        toml::from_str(text).map_err(|e| config_error(py, e.message().to_string(), None))?;
    PyModel::from_config(py, config_from_table(py, table)?)
}

/// A model from a config given as a dict in the nested form of the TOML file.
#[pyfunction]
fn _model_from_dict(py: Python<'_>, doc: &Bound<'_, PyAny>) -> PyResult<PyModel> {
    match to_toml(doc, "")? {
        toml::Value::Table(t) => PyModel::from_config(py, config_from_table(py, t)?),
        _ => Err(PyTypeError::new_err("a config must be a dict")),
    }
}

/// Reads a `larvamech run` config file: the same messages as the command line.
#[pyfunction]
fn load_config(py: Python<'_>, path: std::path::PathBuf) -> PyResult<PyModel> {
    let (config, text) = Config::load(&path).map_err(|r| {
        // The CLI names no field for syntax and shape errors: find it the way serde does.
        let field = std::fs::read_to_string(&path).ok().and_then(|text| {
            let de = toml::Deserializer::parse(&text).ok()?;
            match serde_path_to_error::deserialize::<_, Config>(de) {
                Err(e) if e.path().to_string() != "." => Some(e.path().to_string()),
                _ => None,
            }
        });
        report_error(py, &r, field)
    })?;
    let r = config
        .resolve(&path, &text)
        .map_err(|r| report_error(py, &r, None))?;
    Ok(PyModel {
        config: r.config,
        model: r.model,
    })
}

// ---------------------------------------------------------------------------------------------
// Simulate

/// A Python callable `(t, x, v) -> u` as a controller: the slow path, called once per step with
/// the GIL held. The first exception it raises is kept and re-raised when the run stops.
struct PyCallable {
    f: Py<PyAny>,
    error: Mutex<Option<PyErr>>,
}

impl Controller for PyCallable {
    fn tensions(&self, _: &Model, t: f64, x: &[f64], v: &[f64], _: &[f64], u: &mut [f64]) {
        let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_some() {
            u.fill(0.0);
            return;
        }
        let outcome = Python::attach(|py| -> PyResult<()> {
            let out = self.f.call1(
                py,
                (t, PyArray1::from_slice(py, x), PyArray1::from_slice(py, v)),
            )?;
            let out = out.bind(py);
            let values: Vec<f64> = match out.extract::<PyReadonlyArray1<f64>>() {
                Ok(a) => a.as_slice()?.to_vec(),
                Err(_) => out.extract()?,
            };
            if values.len() != u.len() {
                return Err(PyValueError::new_err(format!(
                    "the control callable returned {} tensions at t = {t}; the model has {} segments",
                    values.len(),
                    u.len()
                )));
            }
            u.copy_from_slice(&values);
            Ok(())
        });
        if let Err(e) = outcome {
            *slot = Some(e);
            u.fill(0.0);
        }
    }
    fn law(&self) -> ControlLaw {
        ControlLaw::General
    }
}

/// Steps per uninterrupted stretch of a run before Python gets to see Ctrl-C (a few ms).
const SLICE_STEPS: u64 = 1 << 16;

/// Runs `sim` to the end as `Simulation::run` does (a sample at 0, every `record_every` steps
/// and at the end), in slices between which Ctrl-C and the callable's errors are checked.
fn run_to_end(
    py: Python<'_>,
    mut sim: Simulation<'_>,
    tr: &mut Trajectory,
    release_gil: bool,
    callable: Option<&PyCallable>,
) -> PyResult<RunResult> {
    fn sample(sim: &mut Simulation<'_>, tr: &mut Trajectory) {
        let u = sim.tensions().to_vec();
        let s = sim.state();
        tr.record(s.t, &s.x, &s.v, &u);
    }
    sample(&mut sim, tr);
    let total = sim.settings().steps();
    let stride = sim.settings().record_every;
    let dt = sim.settings().dt;
    // `at`: steps reached; `next`: the step of the next sample. A stride longer than a slice is
    // crossed in several advances (the fixed-step schemes take the same steps either way).
    let mut at = 0u64;
    let mut next = stride.min(total);
    while !sim.is_finished() {
        let until = at.saturating_add(SLICE_STEPS).min(total);
        let mut stretch = || {
            while !sim.is_finished() && at < until {
                at = next.min(until);
                let diverged = matches!(
                    sim.advance_to(at as f64 * dt),
                    Some(Termination::Diverged(_))
                );
                if at == next {
                    if !diverged {
                        sample(&mut sim, tr);
                    }
                    next = (next + stride).min(total);
                }
            }
        };
        if release_gil {
            py.detach(stretch);
        } else {
            stretch();
        }
        py.check_signals()?;
        if let Some(c) = callable {
            if let Some(e) = c.error.lock().unwrap_or_else(|p| p.into_inner()).take() {
                return Err(e);
            }
        }
    }
    Ok(sim.finish())
}

/// Runs a model with overrides; returns a dict with the arrays, the summary document (JSON text,
/// that of `summary.json`) and the resolved config.
#[pyfunction]
#[pyo3(signature = (model, x0=None, v0=None, control=None, drive=None, scheme=None, dt=None, t_end=None, record_every=None, stop_at_rest=None, max_events=None))]
#[allow(clippy::too_many_arguments)]
fn _simulate<'py>(
    py: Python<'py>,
    model: &PyModel,
    x0: Option<&Bound<'py, PyAny>>,
    v0: Option<&Bound<'py, PyAny>>,
    control: Option<&Bound<'py, PyAny>>,
    drive: Option<&Bound<'py, PyAny>>,
    scheme: Option<&Bound<'py, PyAny>>,
    dt: Option<&Bound<'py, PyAny>>,
    t_end: Option<&Bound<'py, PyAny>>,
    record_every: Option<&Bound<'py, PyAny>>,
    stop_at_rest: Option<&Bound<'py, PyAny>>,
    max_events: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut t = config_to_table(&model.config);
    for (path, value) in [
        (["initial", "x"], x0),
        (["initial", "v"], v0),
        (["run", "scheme"], scheme),
        (["run", "dt"], dt),
        (["run", "t_end"], t_end),
        (["run", "record_every"], record_every),
        (["run", "stop_at_rest"], stop_at_rest),
        (["run", "max_events"], max_events),
    ] {
        if let Some(v) = value {
            set(&mut t, &path, to_toml(v, &path.join("."))?);
        }
    }
    let mut callable = None;
    if let Some(c) = control {
        if c.is_instance_of::<PyString>() {
            set(&mut t, &["control", "kind"], to_toml(c, "control.kind")?);
            if let Some(toml::Value::Table(ct)) = t.get_mut("control") {
                if ct.get("kind").and_then(|k| k.as_str()) == Some("none") {
                    ct.remove("beta");
                }
            }
        } else if c.is_instance_of::<PyDict>() {
            if let toml::Value::Table(given) = to_toml(c, "control")? {
                for (k, v) in given {
                    set(&mut t, &["control", &k], v);
                }
            }
        } else if c.is_callable() {
            if let Some(toml::Value::Table(ct)) = t.get_mut("control") {
                ct.insert("kind".into(), toml::Value::String("none".into()));
                ct.remove("beta");
            }
            callable = Some(PyCallable {
                f: c.clone().unbind(),
                error: Mutex::new(None),
            });
        } else {
            return Err(config_error(
                py,
                format!(
                    "control = {} is not allowed: give \"none\", \"feedback\", a dict such as {{\"kind\": \"feedback\", \"beta\": 0.105}}, or a callable (t, x, v) -> u",
                    c.repr()?
                ),
                Some("control".into()),
            ));
        }
    }
    if let Some(d) = drive {
        let list = if d.is_instance_of::<PyDict>() {
            toml::Value::Array(vec![to_toml(d, "drive[0]")?])
        } else {
            to_toml(d, "drive")?
        };
        t.insert("drive".into(), list);
    }
    let config = config_from_table(py, t)?;
    let resolved = resolve(py, config)?;
    larvamech_cli::run_cmd::check_recording_size(&resolved)
        .map_err(|r| report_error(py, &r, Some("run.record_every".into())))?;
    let Resolved {
        config,
        model: m,
        controller,
        initial,
        settings,
    } = resolved;
    let ctrl: &dyn Controller = match &callable {
        Some(c) => c,
        None => controller.as_ref(),
    };
    let sim = Simulation::new(&m, ctrl, initial, settings)
        .map_err(|e| config_error(py, e.to_string(), Some(e.field.to_string())))?;
    let mut tr = Trajectory::new(&m);
    let result = run_to_end(py, sim, &mut tr, callable.is_none(), callable.as_ref())?;
    let summary = larvamech_cli::run_cmd::summary(&config, &result, tr.len());
    let out = PyDict::new(py);
    let rows = tr.len();
    out.set_item("t", PyArray1::from_vec(py, tr.t))?;
    out.set_item("x", PyArray1::from_vec(py, tr.x).reshape([rows, tr.nodes])?)?;
    out.set_item("v", PyArray1::from_vec(py, tr.v).reshape([rows, tr.nodes])?)?;
    out.set_item(
        "u",
        PyArray1::from_vec(py, tr.u).reshape([rows, tr.segments])?,
    )?;
    out.set_item("summary_json", serde_json_text(&summary))?;
    out.set_item(
        "config_toml",
        toml::to_string(&config).map_err(|e| PyValueError::new_err(e.to_string()))?,
    )?;
    out.set_item(
        "segments",
        m.segments()
            .iter()
            .map(|s| (s.tail, s.head))
            .collect::<Vec<_>>(),
    )?;
    Ok(out)
}

fn serde_json_text(v: &impl std::fmt::Display) -> String {
    v.to_string()
}

/// Normal modes: angular frequencies (ascending) and shapes (`shapes[k]` is mode `k`).
#[pyfunction]
fn _modes<'py>(
    py: Python<'py>,
    model: &PyModel,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyAny>)> {
    let modes = larvamech::normal_modes(&model.model);
    let n = model.model.nodes();
    let k = modes.shapes.len();
    let flat: Vec<f64> = modes.shapes.into_iter().flatten().collect();
    Ok((
        PyArray1::from_vec(py, modes.omega),
        PyArray1::from_vec(py, flat).reshape([k, n])?.into_any(),
    ))
}

// ---------------------------------------------------------------------------------------------
// Sweep

/// A planned sweep: the command line's `Sweep` and, where it was planned, every run validated.
#[pyclass(module = "larvamech._larvamech", name = "SweepPlan", frozen)]
struct SweepPlan {
    sweep: Sweep,
    /// The whole document (base config and `[sweep]`), as shipped to other processes.
    doc: String,
    /// Kind of each column: "int", "float", "str" or "bool".
    kinds: Vec<&'static str>,
    resolved: Vec<Resolved>,
}

fn column_kinds(header: &[String], sweep_table: &toml::Table) -> Vec<&'static str> {
    header
        .iter()
        .map(|c| match c.as_str() {
            "run" | "steps" | "events" | "movements" => "int",
            "status" => "str",
            "diverged" => "bool",
            "t_end"
            | "rest_time"
            | "centre_of_mass_displacement"
            | "kinetic"
            | "elastic"
            | "viscous"
            | "friction"
            | "muscle_work"
            | "drive_work"
            | "initial_energy"
            | "balance_error"
            | "divergence_time" => "float",
            swept => match sweep_table.get(swept) {
                Some(toml::Value::Array(values)) => {
                    let all = |f: fn(&toml::Value) -> bool| values.iter().all(f);
                    if all(|v| v.is_integer()) {
                        "int"
                    } else if all(|v| v.is_integer() || v.is_float()) {
                        "float"
                    } else if all(|v| v.is_bool()) {
                        "bool"
                    } else {
                        "str"
                    }
                }
                _ => "float",
            },
        })
        .collect()
}

impl SweepPlan {
    fn new(
        py: Python<'_>,
        file: &Path,
        text: &str,
        doc: toml::Table,
        validate: bool,
    ) -> PyResult<SweepPlan> {
        let sweep_table = match doc.get("sweep") {
            Some(toml::Value::Table(t)) => t.clone(),
            _ => toml::Table::new(),
        };
        let shipped = ship(&doc)?;
        let sweep = Sweep::from_table(file, text, doc)
            .map_err(|r| report_error(py, &r, Some("sweep".into())))?;
        let resolved = if validate {
            (0..sweep.len())
                .map(|k| sweep.resolve(k))
                .collect::<miette::Result<Vec<_>>>()
                .map_err(|r| report_error(py, &r, None))?
        } else {
            Vec::new()
        };
        let kinds = column_kinds(&sweep.header(), &sweep_table);
        Ok(SweepPlan {
            sweep,
            doc: shipped,
            kinds,
            resolved,
        })
    }
}

/// The document as TOML text in which the `[sweep]` keys keep their order (the columns' order):
/// the serializer would write range tables after the lists.
fn ship(doc: &toml::Table) -> PyResult<String> {
    let mut base = doc.clone();
    let sweep = base.remove("sweep");
    let mut text = toml::to_string(&base).map_err(|e| PyValueError::new_err(e.to_string()))?;
    if let Some(toml::Value::Table(axes)) = sweep {
        text.push_str("\n[sweep]\n");
        for (k, v) in &axes {
            text.push_str(&format!("{} = {v}\n", toml::Value::String(k.clone())));
        }
    }
    Ok(text)
}

#[pymethods]
impl SweepPlan {
    fn __len__(&self) -> usize {
        self.sweep.len()
    }

    /// The columns of `runs.csv`.
    #[getter]
    fn header(&self) -> Vec<String> {
        self.sweep.header()
    }

    /// The type of each column: "int", "float", "str" or "bool".
    #[getter]
    fn kinds(&self) -> Vec<&'static str> {
        self.kinds.clone()
    }

    /// The whole sweep document as TOML text.
    #[getter]
    fn doc(&self) -> String {
        self.doc.clone()
    }

    /// Runs `start..end` on all cores with the GIL released; returns the rows' columns as
    /// Python lists of typed values (empty fields as NaN).
    fn run<'py>(
        &self,
        py: Python<'py>,
        start: usize,
        end: usize,
    ) -> PyResult<Vec<Bound<'py, PyList>>> {
        let end = end.min(self.sweep.len());
        let start = start.min(end);
        let owned;
        let runs: &[Resolved] = if self.resolved.len() == self.sweep.len() {
            &self.resolved[start..end]
        } else {
            owned = (start..end)
                .map(|k| self.sweep.resolve(k))
                .collect::<miette::Result<Vec<_>>>()
                .map_err(|r| report_error(py, &r, None))?;
            &owned
        };
        let rows = py
            .detach(|| self.sweep.rows(start, runs, None, &|_| {}))
            .map_err(|r| report_error(py, &r, None))?;
        let columns: Vec<Bound<'py, PyList>> =
            self.kinds.iter().map(|_| PyList::empty(py)).collect();
        for row in &rows {
            for ((text, kind), col) in row.iter().zip(&self.kinds).zip(&columns) {
                let value: Bound<'py, PyAny> = match *kind {
                    "int" => text
                        .parse::<i64>()
                        .map_err(|e| PyValueError::new_err(e.to_string()))?
                        .into_pyobject(py)?
                        .into_any(),
                    "bool" => PyBool::new(py, text == "true").to_owned().into_any(),
                    "float" if text.is_empty() => PyFloat::new(py, f64::NAN).into_any(),
                    "float" => PyFloat::new(
                        py,
                        text.parse::<f64>()
                            .map_err(|e| PyValueError::new_err(e.to_string()))?,
                    )
                    .into_any(),
                    _ => PyString::new(py, text).into_any(),
                };
                col.append(value)?;
            }
        }
        Ok(columns)
    }

    /// Pickles as its document (the receiving process re-plans it without re-validating every
    /// run: it was validated where it was planned).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let py = slf.py();
        let f = py
            .import("larvamech._larvamech")?
            .getattr("_sweep_from_doc")?;
        Ok((f, (slf.get().doc.clone(),)))
    }
}

#[pyfunction]
fn _sweep_from_doc(py: Python<'_>, doc: &str) -> PyResult<SweepPlan> {
    let table: toml::Table =
        toml::from_str(doc).map_err(|e| config_error(py, e.message().to_string(), None))?;
    SweepPlan::new(py, Path::new(""), "", table, false)
}

/// Plans a sweep. `base` is a config dict or the path of a TOML file; `axes` maps config paths
/// to lists of values or range dicts (`None`: the file's own `[sweep]` table); `mode` is "grid"
/// or "zip" (`None`: the file's, or grid).
#[pyfunction]
#[pyo3(signature = (base, axes=None, mode=None))]
fn _sweep_plan(
    py: Python<'_>,
    base: &Bound<'_, PyAny>,
    axes: Option<&Bound<'_, PyAny>>,
    mode: Option<&Bound<'_, PyAny>>,
) -> PyResult<SweepPlan> {
    let (file, text, mut doc) = if let Ok(path) = base.extract::<std::path::PathBuf>() {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            config_error(
                py,
                format!("cannot read the sweep file {}: {e}", path.display()),
                None,
            )
        })?;
        let doc: toml::Table = toml::from_str(&text).map_err(|e| {
            config_error(
                py,
                format!("{}: {}", path.display(), e.message().trim_end()),
                None,
            )
        })?;
        (path, text, doc)
    } else {
        match to_toml(base, "")? {
            toml::Value::Table(t) => (std::path::PathBuf::new(), String::new(), t),
            _ => {
                return Err(PyTypeError::new_err(
                    "base must be a config dict or the path of a TOML file",
                ));
            }
        }
    };
    if let Some(axes) = axes {
        let dict = axes
            .cast::<PyDict>()
            .map_err(|_| PyTypeError::new_err("axes must be a dict of config path -> values"))?;
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            let key: String = k.extract()?;
            let value = to_toml(&v, &format!("sweep.\"{key}\""))?;
            table.insert(key, value);
        }
        doc.insert("sweep".into(), toml::Value::Table(table));
    }
    if let Some(m) = mode {
        let m = to_toml(m, "sweep.mode")?;
        match doc.get_mut("sweep") {
            Some(toml::Value::Table(t)) => {
                t.insert("mode".into(), m);
            }
            _ => {
                return Err(config_error(
                    py,
                    "mode is given but there is no axis to sweep: pass axes, or a file with a [sweep] table".into(),
                    Some("sweep".into()),
                ));
            }
        }
    }
    SweepPlan::new(py, &file, &text, doc, true)
}

/// The CSV text of a table as `larvamech sweep` writes `runs.csv`: numbers in the command
/// line's shortest round-trip form, NaN as an empty field, booleans as `true`/`false`.
#[pyfunction]
fn _csv_text(header: Vec<String>, columns: Vec<Bound<'_, PyList>>) -> PyResult<String> {
    let rows = columns.first().map_or(0, |c| c.len());
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut record = Vec::with_capacity(columns.len());
    for k in 0..rows {
        record.clear();
        for col in &columns {
            let v = col.get_item(k)?;
            record.push(if v.is_instance_of::<PyBool>() {
                v.extract::<bool>()?.to_string()
            } else if v.is_instance_of::<PyInt>() {
                v.str()?.to_string()
            } else if v.is_instance_of::<PyFloat>() {
                let f: f64 = v.extract()?;
                if f.is_nan() { String::new() } else { number(f) }
            } else if v.is_none() {
                String::new()
            } else {
                v.str()?.to_string()
            });
        }
        w.write_record(&record)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| PyValueError::new_err(e.to_string()))
}

// ---------------------------------------------------------------------------------------------
// Stepping for the Gymnasium environment

/// Tensions held fixed over a control step (the action of an environment step).
struct Hold(Vec<f64>);

impl Controller for Hold {
    fn tensions(&self, _: &Model, _: f64, _: &[f64], _: &[f64], _: &[f64], u: &mut [f64]) {
        u.copy_from_slice(&self.0);
    }
}

/// A body advanced one control step at a time: the engine behind `larvamech.gym.CrawlEnv`.
#[pyclass(module = "larvamech._larvamech", name = "Stepper")]
struct Stepper {
    model: Model,
    state: State,
    settings: RunSettings,
    time: f64,
    hold: Hold,
}

#[pymethods]
impl Stepper {
    /// A stepper for `model` taking `frame_skip` engine steps of `dt` per control step.
    #[new]
    #[pyo3(signature = (model, frame_skip=10, dt=1e-3, scheme="symplectic"))]
    fn new(
        py: Python<'_>,
        model: &PyModel,
        frame_skip: u64,
        dt: f64,
        scheme: &str,
    ) -> PyResult<Stepper> {
        let mut t = config_to_table(&model.config);
        set(&mut t, &["run", "dt"], toml::Value::Float(dt));
        set(
            &mut t,
            &["run", "t_end"],
            toml::Value::Float(dt * frame_skip as f64),
        );
        set(
            &mut t,
            &["run", "record_every"],
            toml::Value::Integer(frame_skip.max(1).min(i64::MAX as u64) as i64),
        );
        set(
            &mut t,
            &["run", "scheme"],
            toml::Value::String(scheme.into()),
        );
        if frame_skip == 0 {
            return Err(config_error(
                py,
                "frame_skip = 0 is not allowed: must be >= 1".into(),
                Some("frame_skip".into()),
            ));
        }
        let r = resolve(py, config_from_table(py, t)?)?;
        let segments = r.model.segments().len();
        Ok(Stepper {
            state: r.initial,
            model: r.model,
            settings: r.settings,
            time: 0.0,
            hold: Hold(vec![0.0; segments]),
        })
    }

    /// Puts the body at `(x, v)` at time 0.
    fn reset(&mut self, py: Python<'_>, x: Vec<f64>, v: Vec<f64>) -> PyResult<()> {
        self.state = State::new(&self.model, x, v)
            .map_err(|e| config_error(py, e.to_string(), Some(e.field.to_string())))?;
        self.time = 0.0;
        Ok(())
    }

    /// Holds the tensions `action` (clamped into `[0, d]`) for one control step; returns the
    /// centre-of-mass progress, the muscle work of the step, and whether the run diverged.
    fn step(
        &mut self,
        py: Python<'_>,
        action: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<(f64, f64, bool)> {
        let a = action.as_slice()?;
        if a.len() != self.hold.0.len() {
            return Err(PyValueError::new_err(format!(
                "the action has {} entries; the body has {} segments",
                a.len(),
                self.hold.0.len()
            )));
        }
        self.hold.0.copy_from_slice(a);
        self.model.clamp_tensions(&mut self.hold.0);
        let mut start = self.state.clone();
        start.t = 0.0;
        let (model, hold, settings) = (&self.model, &self.hold, self.settings);
        let result = py.detach(|| {
            Simulation::new(model, hold, start, settings).map(|mut sim| {
                sim.advance_to(settings.t_end);
                sim.finish()
            })
        });
        let result = result.map_err(|e| PyValueError::new_err(e.to_string()))?;
        self.time += result.state.t;
        self.state = result.state;
        let diverged = matches!(result.termination, Termination::Diverged(_));
        Ok((
            result.centre_of_mass_displacement,
            result.energy.muscle_work,
            diverged,
        ))
    }

    /// Time since the reset.
    #[getter]
    fn time(&self) -> f64 {
        self.time
    }

    /// Displacements now.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.state.x)
    }

    /// Velocities now.
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.state.v)
    }

    /// The observation: segment strains, strain rates, and 1.0 for each node at rest (stuck).
    fn observe<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let (x, v) = (&self.state.x, &self.state.v);
        let segs = self.model.segments();
        let mut obs = Vec::with_capacity(2 * segs.len() + x.len());
        obs.extend(segs.iter().map(|s| x[s.head] - x[s.tail]));
        obs.extend(segs.iter().map(|s| v[s.head] - v[s.tail]));
        obs.extend(v.iter().map(|&vi| f64::from(u8::from(vi == 0.0))));
        PyArray1::from_vec(py, obs)
    }
}

#[pymodule]
fn _larvamech(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_class::<SweepPlan>()?;
    m.add_class::<Stepper>()?;
    m.add_function(wrap_pyfunction!(load_config, m)?)?;
    m.add_function(wrap_pyfunction!(_model_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(_model_from_dict, m)?)?;
    m.add_function(wrap_pyfunction!(_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(_modes, m)?)?;
    m.add_function(wrap_pyfunction!(_sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(_sweep_from_doc, m)?)?;
    m.add_function(wrap_pyfunction!(_csv_text, m)?)?;
    m.add("__version__", larvamech::VERSION)?;
    Ok(())
}
