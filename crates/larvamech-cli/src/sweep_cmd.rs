//! `larvamech sweep SWEEP.toml --out DIR`: many runs of one base config, one table row each.
//!
//! A sweep file is a `run` config plus a `[sweep]` table naming config paths and their values.
//! Runs are validated before any starts, executed in parallel in chunks, and the table is
//! rewritten atomically after every chunk, so an interrupted sweep (Ctrl-C, or `--limit`) leaves
//! a valid partial table that `--resume` continues; a signal also stops the runs of the current
//! chunk (they poll its token), keeping the rows of those that finished before. Rows are in run
//! order and their text does not depend on the thread count.

use crate::config::{Config, Resolved};
use crate::output::{OutDir, number};
use crate::say;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use larvamech::{Cancel, NoRecord, RunResult, Simulation, Termination, Trajectory};
use miette::{Result, WrapErr, miette};
use rayon::prelude::*;
use std::path::Path;
use std::process::ExitCode;

/// Options of `sweep`.
pub struct Options<'a> {
    /// The sweep file.
    pub file: &'a Path,
    /// Output directory.
    pub out: &'a Path,
    /// Write into a non-empty directory.
    pub force: bool,
    /// Continue a partial sweep in `out`.
    pub resume: bool,
    /// Keep one `.npz` trajectory per run.
    pub keep_trajectories: bool,
    /// Run at most this many runs now (the rest is left for `--resume`).
    pub limit: Option<usize>,
    /// No progress bar or summary.
    pub quiet: bool,
}

/// How the axes combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Grid,
    Zip,
}

/// One swept parameter.
#[derive(Debug, Clone)]
struct Axis {
    path: String,
    values: Vec<toml::Value>,
}

/// The runs of a sweep: one list of `(path, value)` per run.
pub struct Plan {
    mode: Mode,
    axes: Vec<Axis>,
    runs: Vec<Vec<usize>>,
}

fn parse_axis(path: &str, spec: &toml::Value) -> Result<Axis> {
    let values = match spec {
        toml::Value::Array(values) if !values.is_empty() => values.clone(),
        toml::Value::Array(_) => {
            return Err(miette!(
                "sweep.\"{path}\" = [] is not allowed: give at least one value"
            ));
        }
        toml::Value::Table(range) => {
            let num = |key: &str| -> Result<f64> {
                match range.get(key) {
                    Some(toml::Value::Float(v)) => Ok(*v),
                    Some(toml::Value::Integer(v)) => Ok(*v as f64),
                    Some(other) => Err(miette!(
                        "sweep.\"{path}\".{key} = {} is not allowed: must be a number",
                        crate::excerpt::shorten(&other.to_string(), 80)
                    )),
                    None => Err(miette!(
                        "sweep.\"{path}\" is a range and needs `{key}`: write {{ start = .., stop = .., num = .. }}"
                    )),
                }
            };
            for key in range.keys() {
                if !["start", "stop", "num", "scale"].contains(&key.as_str()) {
                    return Err(miette!(
                        "sweep.\"{path}\".{key} is not a range key: expected start, stop, num, scale"
                    ));
                }
            }
            let (start, stop) = (num("start")?, num("stop")?);
            let count = match range.get("num") {
                Some(toml::Value::Integer(n)) if (1..=10_000_000).contains(n) => *n as usize,
                Some(other) => {
                    return Err(miette!(
                        "sweep.\"{path}\".num = {} is not allowed: must be an integer from 1 to 10000000",
                        crate::excerpt::shorten(&other.to_string(), 80)
                    ));
                }
                None => return Err(miette!("sweep.\"{path}\" is a range and needs `num`")),
            };
            let scale = match range.get("scale") {
                None => "linear",
                Some(toml::Value::String(s)) if s == "linear" || s == "log" => s.as_str(),
                Some(other) => {
                    return Err(miette!(
                        "sweep.\"{path}\".scale = {} is not allowed: expected \"linear\" or \"log\"",
                        crate::excerpt::shorten(&other.to_string(), 80)
                    ));
                }
            };
            if !start.is_finite() || !stop.is_finite() {
                return Err(miette!("sweep.\"{path}\": start and stop must be finite"));
            }
            if scale == "log" && (start <= 0.0 || stop <= 0.0) {
                return Err(miette!(
                    "sweep.\"{path}\": a log range needs start > 0 and stop > 0, got {start} and {stop}"
                ));
            }
            (0..count)
                .map(|k| {
                    let f = if count == 1 {
                        0.0
                    } else {
                        k as f64 / (count - 1) as f64
                    };
                    let v = if scale == "log" {
                        (start.ln() + f * (stop.ln() - start.ln())).exp()
                    } else {
                        start + f * (stop - start)
                    };
                    // Land exactly on the end points.
                    let v = if k + 1 == count && count > 1 {
                        stop
                    } else if k == 0 {
                        start
                    } else {
                        v
                    };
                    toml::Value::Float(v)
                })
                .collect()
        }
        other => {
            return Err(miette!(
                "sweep.\"{path}\" = {} is not allowed: give a list of values or a range table",
                crate::excerpt::shorten(&other.to_string(), 80)
            ));
        }
    };
    Ok(Axis {
        path: path.to_string(),
        values,
    })
}

/// The most runs one sweep may have.
const MAX_RUNS: usize = 10_000_000;

/// The number of runs of axes of these lengths, as text: exact when it fits in 128 bits,
/// otherwise as a power of ten (a grid's size, not a wrapped or saturated integer).
fn grid_size(mode: Mode, lengths: &[usize]) -> String {
    if mode == Mode::Zip {
        return lengths.first().copied().unwrap_or(0).to_string();
    }
    match lengths
        .iter()
        .try_fold(1u128, |n, &l| n.checked_mul(l as u128))
    {
        Some(n) => n.to_string(),
        None => {
            let log10: f64 = lengths.iter().map(|&l| (l as f64).log10()).sum();
            format!("about 1e{}", log10.floor())
        }
    }
}

fn plan(sweep: &toml::Table) -> Result<Plan> {
    let mut mode = Mode::Grid;
    let mut axes = Vec::new();
    // The size first, from the lists' lengths and the ranges' `num`, so that a runaway grid is
    // refused before its values are built.
    let lengths: Vec<usize> = sweep
        .iter()
        .filter(|(key, _)| key.as_str() != "mode")
        .map(|(_, spec)| match spec {
            toml::Value::Array(values) => values.len(),
            toml::Value::Table(range) => match range.get("num") {
                Some(toml::Value::Integer(n)) => usize::try_from(*n).unwrap_or(0),
                _ => 0,
            },
            _ => 0,
        })
        .collect();
    let zip = sweep.get("mode").and_then(|m| m.as_str()) == Some("zip");
    let early = if zip { Mode::Zip } else { Mode::Grid };
    // (An axis too long by itself is reported by its own check below, naming it.)
    if !lengths.is_empty() && lengths.iter().all(|&n| (1..=MAX_RUNS).contains(&n)) {
        let size = lengths
            .iter()
            .try_fold(1usize, |n, &l| n.checked_mul(l))
            .unwrap_or(usize::MAX);
        if early == Mode::Grid && size > MAX_RUNS {
            return Err(miette!(
                "the sweep has {} runs; at most {MAX_RUNS} are allowed: split it into several sweeps",
                grid_size(early, &lengths)
            ));
        }
    }
    for (key, value) in sweep {
        if key == "mode" {
            mode = match value.as_str() {
                Some("grid") => Mode::Grid,
                Some("zip") => Mode::Zip,
                _ => {
                    return Err(miette!(
                        "sweep.mode = {} is not allowed: expected \"grid\" or \"zip\"",
                        crate::excerpt::shorten(&value.to_string(), 80)
                    ));
                }
            };
            continue;
        }
        axes.push(parse_axis(key, value)?);
    }
    if axes.is_empty() {
        return Err(miette!(
            "the [sweep] table names no parameter: add e.g. \"damping.zeta\" = [0.0, 0.5]"
        ));
    }
    let count = match mode {
        Mode::Zip => axes[0].values.len(),
        Mode::Grid => axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .unwrap_or(usize::MAX),
    };
    if count > MAX_RUNS {
        return Err(miette!(
            "the sweep has {} runs; at most {MAX_RUNS} are allowed: split it into several sweeps",
            grid_size(
                mode,
                &axes.iter().map(|a| a.values.len()).collect::<Vec<_>>()
            )
        ));
    }
    let runs = match mode {
        Mode::Zip => {
            let n = axes[0].values.len();
            if let Some(bad) = axes.iter().find(|a| a.values.len() != n) {
                return Err(miette!(
                    "sweep.mode = \"zip\" needs lists of one length: \"{}\" has {} values, \"{}\" has {}",
                    axes[0].path,
                    n,
                    bad.path,
                    bad.values.len()
                ));
            }
            (0..n).map(|k| vec![k; axes.len()]).collect()
        }
        Mode::Grid => {
            // Cartesian product, the first axis varying slowest.
            let mut runs = vec![vec![]];
            for axis in &axes {
                runs = runs
                    .into_iter()
                    .flat_map(|prefix: Vec<usize>| {
                        (0..axis.values.len()).map(move |k| [prefix.clone(), vec![k]].concat())
                    })
                    .collect();
            }
            runs
        }
    };
    Ok(Plan { mode, axes, runs })
}

/// The config of run `k`.
fn run_config(
    base: &toml::Table,
    plan: &Plan,
    k: usize,
    file: &Path,
    text: &str,
) -> Result<Resolved> {
    let mut t = base.clone();
    for (axis, &i) in plan.axes.iter().zip(&plan.runs[k]) {
        set_path(&mut t, &axis.path, axis.values[i].clone())?;
    }
    let describe = || {
        plan.axes
            .iter()
            .zip(&plan.runs[k])
            .map(|(a, &i)| {
                let value = crate::excerpt::shorten(&a.values[i].to_string(), 80);
                format!("{} = {value}", a.path)
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let config: Config = toml::Value::Table(t)
        .try_into()
        .map_err(|e: toml::de::Error| {
            miette!(
                "run {k} ({}): {}",
                describe(),
                crate::excerpt::shorten(e.message(), 400)
            )
        })?;
    config
        .resolve(file, text)
        .wrap_err_with(|| format!("in run {k} of the sweep ({})", describe()))
}

/// Sets `path` (dotted keys, `name[i]` for list entries) in `table` to `value`.
fn set_path(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<()> {
    let mut root = toml::Value::Table(std::mem::take(table));
    let result = set_in(&mut root, &path.split('.').collect::<Vec<_>>(), path, value);
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    result
}

fn set_in(node: &mut toml::Value, parts: &[&str], path: &str, value: toml::Value) -> Result<()> {
    let part = parts[0];
    let (name, index) = match part.find('[') {
        Some(open) if part.ends_with(']') => {
            let i: usize = part[open + 1..part.len() - 1]
                .parse()
                .map_err(|_| miette!("sweep key \"{path}\": `{part}` has a bad index"))?;
            (&part[..open], Some(i))
        }
        _ => (part, None),
    };
    let table = node.as_table_mut().ok_or_else(|| {
        miette!("sweep key \"{path}\": `{name}` is inside something that is not a table")
    })?;
    let last = parts.len() == 1;
    match (index, last) {
        (None, true) => {
            table.insert(name.to_string(), value);
            Ok(())
        }
        (None, false) => {
            let child = table
                .entry(name.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            set_in(child, &parts[1..], path, value)
        }
        (Some(i), _) => {
            let arr = table
                .get_mut(name)
                .and_then(|v| v.as_array_mut())
                .ok_or_else(|| {
                    miette!("sweep key \"{path}\": the base config has no list `{name}` to index")
                })?;
            let len = arr.len();
            let slot = arr.get_mut(i).ok_or_else(|| {
                miette!("sweep key \"{path}\": `{name}` has {len} entries, so [{i}] does not exist")
            })?;
            if last {
                *slot = value;
                Ok(())
            } else {
                set_in(slot, &parts[1..], path, value)
            }
        }
    }
}

/// The summary columns before the float ones.
const LEAD_COLUMNS: [&str; 6] = [
    "status",
    "t_end",
    "steps",
    "events",
    "movements",
    "rest_time",
];

/// How a float column's value is read from a result.
type Value = fn(&RunResult) -> f64;

/// The columns of one float each (after [`LEAD_COLUMNS`]): the name, and the value of a result.
/// [`row_fields`] writes them and [`check_result_fields`] checks them from this one list.
const FLOAT_COLUMNS: [(&str, Value); 9] = [
    ("centre_of_mass_displacement", |r| {
        r.centre_of_mass_displacement
    }),
    ("kinetic", |r| r.energy.kinetic),
    ("elastic", |r| r.energy.elastic),
    ("viscous", |r| r.energy.viscous),
    ("friction", |r| r.energy.friction),
    ("muscle_work", |r| r.energy.muscle_work),
    ("drive_work", |r| r.energy.drive_work),
    ("initial_energy", |r| r.energy.initial),
    ("balance_error", |r| r.energy.balance_error),
];

/// The summary columns after the float ones.
const TAIL_COLUMNS: [&str; 2] = ["diverged", "divergence_time"];

/// The summary columns of every row, after `run` and the swept parameters.
fn summary_columns() -> impl Iterator<Item = &'static str> {
    LEAD_COLUMNS
        .into_iter()
        .chain(FLOAT_COLUMNS.iter().map(|(name, _)| *name))
        .chain(TAIL_COLUMNS)
}

/// A finished run as table fields (text, exactly as written).
fn row_fields(k: usize, plan: &Plan, r: &RunResult) -> Vec<String> {
    let mut f = vec![k.to_string()];
    f.extend(
        plan.axes
            .iter()
            .zip(&plan.runs[k])
            .map(|(a, &i)| value_text(&a.values[i])),
    );
    let (status, diverged, when) = match &r.termination {
        Termination::Completed => ("completed", "false", String::new()),
        Termination::AtRest => ("at_rest", "false", String::new()),
        Termination::Diverged(d) => ("diverged", "true", number(d.t)),
        Termination::TooManyEvents { .. } => ("too_many_events", "false", String::new()),
        _ => ("cancelled", "false", String::new()),
    };
    f.push(status.into());
    f.push(number(r.state.t));
    f.push(r.steps.to_string());
    f.push(r.events.to_string());
    f.push(r.movements().to_string());
    f.push(r.rest_time.map(number).unwrap_or_default());
    f.extend(FLOAT_COLUMNS.iter().map(|(_, value)| number(value(r))));
    f.push(diverged.into());
    f.push(when);
    f
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(x) => number(*x),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// The columns of `runs.csv`.
pub fn header(plan: &Plan) -> Vec<String> {
    std::iter::once("run".to_string())
        .chain(plan.axes.iter().map(|a| a.path.clone()))
        .chain(summary_columns().map(String::from))
        .collect()
}

/// Rewrites `runs.csv`; with `parquet`, `runs.parquet` too (once per invocation: rewriting it
/// after every chunk would make a long sweep quadratic; `--resume` reads only the CSV). Never
/// stopped by a signal: this is what keeps the finished runs.
fn write_table(
    dir: &OutDir,
    header: &[String],
    plan: &Plan,
    rows: &[Vec<String>],
    parquet: bool,
) -> Result<()> {
    dir.write_csv_always("runs.csv", header, rows)?;
    if parquet {
        #[cfg(feature = "files")]
        {
            let text_axes: Vec<bool> = plan
                .axes
                .iter()
                .map(|a| !a.values.iter().all(|v| v.is_float() || v.is_integer()))
                .collect();
            crate::parquet_out::write_runs(dir, header, &text_axes, rows)?;
        }
        #[cfg(not(feature = "files"))]
        {
            let _ = plan;
            return Err(miette!(
                "runs.parquet: this build of larvamech-cli has no Parquet writer (feature \
                 `files`); runs.csv was written"
            ));
        }
    }
    Ok(())
}

/// The identity of this sweep (`crate::sweep_identity`).
fn identity_of(plan: &Plan, mode: Mode, first: &Resolved) -> serde_json::Value {
    let axes = plan
        .axes
        .iter()
        .map(|a| {
            serde_json::json!({
                "path": a.path,
                "values": a.values.iter().map(value_text).collect::<Vec<_>>(),
            })
        })
        .collect();
    let mode = match mode {
        Mode::Grid => "grid",
        Mode::Zip => "zip",
    };
    crate::sweep_identity::identity(&first.config, mode, serde_json::Value::Array(axes))
}

/// Rows already in `DIR/runs.csv`, checked against the plan: the header, the run number and
/// swept values of every row, and every result field (it parses, is written as this program
/// writes it, and is in range), so that an edited or damaged table is refused, not continued.
fn existing_rows(dir: &Path, header: &[String], plan: &Plan) -> Result<Vec<Vec<String>>> {
    let path = dir.join("runs.csv");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let bad = |what: String| {
        miette!(
            help = "start the sweep again with --force and without --resume",
            "cannot resume from {}: {what}",
            path.display()
        )
    };
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(&path)
        .map_err(|e| miette!("cannot read {}: {e}", path.display()))?;
    let found: Vec<String> = reader
        .headers()
        .map_err(|e| bad(format!("its header cannot be read ({e})")))?
        .iter()
        .map(String::from)
        .collect();
    if found != header {
        return Err(bad(format!(
            "it has columns {}, but this sweep writes {}: it comes from another sweep",
            crate::excerpt::shorten(&found.join(","), 200),
            crate::excerpt::shorten(&header.join(","), 200)
        )));
    }
    let mut rows = Vec::new();
    for (k, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(format!("row {k} cannot be read ({e})")))?;
        let fields: Vec<String> = record.iter().map(String::from).collect();
        if fields.len() != header.len() {
            return Err(bad(format!(
                "row {k} has {} fields, {} expected",
                fields.len(),
                header.len()
            )));
        }
        if k >= plan.runs.len() {
            return Err(bad(format!(
                "it has more rows than this sweep has runs ({})",
                plan.runs.len()
            )));
        }
        let expected: Vec<String> = std::iter::once(k.to_string())
            .chain(
                plan.axes
                    .iter()
                    .zip(&plan.runs[k])
                    .map(|(a, &i)| value_text(&a.values[i])),
            )
            .collect();
        if fields[..expected.len()] != expected[..] {
            return Err(bad(format!(
                "row {k} does not match run {k} of this sweep ({} where this sweep has {}): it comes from another sweep",
                crate::excerpt::shorten(&fields[..expected.len()].join(","), 200),
                crate::excerpt::shorten(&expected.join(","), 200)
            )));
        }
        check_result_fields(&fields[expected.len()..])
            .map_err(|(column, why)| bad(format!("row {k}, column {column}: {why}")))?;
        rows.push(fields);
    }
    Ok(rows)
}

/// Checks the summary fields of a row (in [`summary_columns`] order) as [`row_fields`] writes
/// them; the error names the column.
fn check_result_fields(f: &[String]) -> std::result::Result<(), (&'static str, String)> {
    let col = |name: &'static str| {
        let i = summary_columns()
            .position(|c| c == name)
            .expect("a summary column");
        (name, f[i].as_str())
    };
    let fail = |name: &'static str, v: &str, why: &str| {
        Err((
            name,
            format!("{} {why}", crate::excerpt::shorten(&format!("{v:?}"), 60)),
        ))
    };
    let (name, status) = col("status");
    if !["completed", "at_rest", "diverged", "too_many_events"].contains(&status) {
        return fail(
            name,
            status,
            "is not a status (completed, at_rest, diverged, too_many_events)",
        );
    }
    let diverged = status == "diverged";
    // A number exactly as `number` writes it: editing a cell by hand rarely keeps that form.
    let canonical = |name: &'static str,
                     v: &str,
                     finite: bool|
     -> std::result::Result<(), (&'static str, String)> {
        match v.parse::<f64>() {
            Ok(x) if number(x) == v && (!finite || x.is_finite()) => Ok(()),
            Ok(_) if finite => fail(name, v, "is not a finite number as this program writes it"),
            _ => fail(name, v, "is not a number as this program writes it"),
        }
    };
    for name in ["steps", "events", "movements"] {
        let (name, v) = col(name);
        if v.parse::<u64>().map(|n| n.to_string()) != Ok(v.to_string()) {
            return fail(name, v, "is not a count (a non-negative integer)");
        }
    }
    let (name, t_end) = col("t_end");
    canonical(name, t_end, true)?;
    if t_end.starts_with('-') {
        return fail(name, t_end, "is negative");
    }
    let (name, rest) = col("rest_time");
    if !rest.is_empty() {
        canonical(name, rest, true)?;
    }
    for (name, _) in FLOAT_COLUMNS {
        let (name, v) = col(name);
        canonical(name, v, !diverged)?;
        // Kinetic energy and a relative error cannot be negative.
        if ["kinetic", "balance_error"].contains(&name) && v.starts_with('-') {
            return fail(name, v, "is negative");
        }
    }
    let (name, flag) = col("diverged");
    if flag != if diverged { "true" } else { "false" } {
        return fail(name, flag, &format!("does not agree with status {status}"));
    }
    let (name, when) = col("divergence_time");
    match (diverged, when.is_empty()) {
        (true, false) => canonical(name, when, true)?,
        (false, true) => {}
        (true, true) => return fail(name, when, "is empty in a diverged row"),
        (false, false) => return fail(name, when, "is given in a row that did not diverge"),
    }
    Ok(())
}

/// Runs a group on the batched engine, if it can share it (stopping once `cancel` is set).
fn batched(group: &[Resolved], cancel: Option<&Cancel>) -> Option<Vec<RunResult>> {
    let first = group.first()?;
    let s = first.settings;
    if group.len() < 2 || group.iter().any(|r| r.settings != s) {
        return None;
    }
    let models: Vec<&larvamech::Model> = group.iter().map(|r| &r.model).collect();
    let controllers: Vec<&dyn larvamech::Controller> =
        group.iter().map(|r| r.controller.as_ref()).collect();
    let states: Vec<larvamech::State> = group.iter().map(|r| r.initial.clone()).collect();
    match cancel {
        Some(c) => larvamech::batch::run_batch_cancellable(&models, &controllers, &states, s, c),
        None => larvamech::batch::run_batch(&models, &controllers, &states, s),
    }
    .ok()
}

/// Takes the `[sweep]` table out of a sweep file's document and expands it into runs.
pub fn split(mut base: toml::Table, file: &Path) -> Result<(toml::Table, Plan)> {
    let sweep = match base.remove("sweep") {
        Some(toml::Value::Table(t)) => t,
        Some(_) => return Err(miette!("{}: `sweep` must be a table", file.display())),
        None => {
            return Err(miette!(
                "{}: no [sweep] table; add one naming the parameters to vary",
                file.display()
            ));
        }
    };
    let plan = plan(&sweep).map_err(|e| miette!("{}: {e}", file.display()))?;
    Ok((base, plan))
}

/// Every run's config, validated (before any run starts).
pub fn resolve_runs(
    base: &toml::Table,
    plan: &Plan,
    file: &Path,
    text: &str,
) -> Result<Vec<Resolved>> {
    (0..plan.runs.len())
        .map(|k| run_config(base, plan, k, file, text))
        .collect()
}

/// The runs of one chunk as groups `(first, end)`: groups of four batches' worth share the
/// batched engine (so that it can refill a lane whose body came to rest with the next body of
/// its group); runs that keep a trajectory go one by one.
pub fn groups(next: usize, upto: usize, keep: bool) -> Vec<(usize, usize)> {
    let lanes = 4 * larvamech::batch::LANES;
    if keep {
        (next..upto).map(|k| (k, k + 1)).collect()
    } else {
        (next..upto)
            .step_by(lanes)
            .map(|k| (k, (k + lanes).min(upto)))
            .collect()
    }
}

/// Runs per chunk (between two rewrites of the table).
pub fn chunk_len() -> usize {
    2 * 4 * larvamech::batch::LANES * rayon::current_num_threads().max(1)
}

/// The rows of runs `a..b`: on the batched engine when the group can share it (its results
/// are bit for bit those of the one-body path), else one by one. With `cancel`, the runs stop
/// once it is set and only the rows finished before are returned (see `rows_at`).
pub fn group_rows(
    resolved: &[Resolved],
    plan: &Plan,
    (a, b): (usize, usize),
    cancel: Option<&Cancel>,
) -> Result<Vec<Vec<String>>> {
    rows_at(&resolved[a..b], a, plan, None, cancel)
}

/// The rows of `group`, whose first run is run `first` of the sweep. With `cancel`, the runs
/// stop once it is set, and only the rows of the runs finished before the first stopped one
/// are returned (fewer than the group's runs): a table of them is a prefix of the sweep's.
fn rows_at(
    group: &[Resolved],
    first: usize,
    plan: &Plan,
    keep: Option<&OutDir>,
    cancel: Option<&Cancel>,
) -> Result<Vec<Vec<String>>> {
    let stopped = |r: &RunResult| matches!(r.termination, Termination::Cancelled);
    let mut rows = Vec::with_capacity(group.len());
    match batched(group, cancel) {
        Some(results) => {
            for (i, r) in results.iter().enumerate() {
                if stopped(r) {
                    break;
                }
                rows.push(row_fields(first + i, plan, r));
            }
        }
        None => {
            for (i, r) in group.iter().enumerate() {
                let result = single(r, first + i, keep, cancel)?;
                if stopped(&result) {
                    break;
                }
                rows.push(row_fields(first + i, plan, &result));
            }
        }
    }
    Ok(rows)
}

/// Runs one body on the one-body path, keeping its trajectory in `keep` if given (unless the
/// run was stopped by `cancel`: a trajectory cut short is not written).
fn single(
    r: &Resolved,
    k: usize,
    keep: Option<&OutDir>,
    cancel: Option<&Cancel>,
) -> Result<RunResult> {
    let mut sim = Simulation::new(
        &r.model,
        r.controller.as_ref(),
        r.initial.clone(),
        r.settings,
    )
    .map_err(|e| miette!("run {k}: {e}"))?;
    if let Some(c) = cancel {
        sim = sim.with_cancel(c.clone());
    }
    Ok(if let Some(dir) = keep {
        let mut tr = Trajectory::new(&r.model);
        let result = sim.run(&mut tr);
        if !matches!(result.termination, Termination::Cancelled) {
            // The directory was prepared (and cleared of stale temporaries) before the runs.
            let traj_dir = OutDir::at(&dir.path().join("trajectories"));
            crate::run_cmd::write_npz_named(&traj_dir, &format!("run_{k:06}.npz"), &tr)?;
        }
        result
    } else {
        sim.run(&mut NoRecord)
    })
}

/// Runs the sweep.
pub fn sweep(opts: Options<'_>) -> Result<ExitCode> {
    let text = std::fs::read_to_string(opts.file)
        .map_err(|e| miette!("cannot read the sweep file {}: {e}", opts.file.display()))?;
    let document: toml::Table = toml::from_str(&text).map_err(|e| {
        miette!(
            "{}: {}",
            opts.file.display(),
            crate::excerpt::shorten(e.message(), 400)
        )
    })?;
    let (base, plan) = split(document, opts.file)?;
    // Validate every run before starting any.
    let resolved = resolve_runs(&base, &plan, opts.file, &text)?;

    if opts.keep_trajectories {
        for r in &resolved {
            crate::run_cmd::check_recording_size(r)?;
        }
    }
    let header = header(&plan);
    let identity = identity_of(&plan, plan.mode, &resolved[0]);
    let dir = OutDir::prepare(opts.out, opts.force || opts.resume)?;
    let mut rows = if opts.resume {
        let recorded = crate::sweep_identity::verify(dir.path(), &identity)?;
        if !recorded && dir.path().join("runs.csv").exists() {
            return Err(miette!(
                help = "start the sweep again with --force and without --resume",
                "cannot resume into {}: runs.csv is there but {} is not, so nothing says which sweep the table belongs to",
                dir.path().display(),
                crate::sweep_identity::FILE
            ));
        }
        existing_rows(dir.path(), &header, &plan)?
    } else {
        // A fresh sweep: an old table goes before the new identity is written, so that the
        // identity beside a table is always that table's.
        for old in ["runs.csv", "runs.parquet"] {
            dir.remove(old)?;
        }
        Vec::new()
    };
    crate::sweep_identity::write(&dir, &identity)?;
    let start = rows.len();
    let end = opts
        .limit
        .map_or(plan.runs.len(), |l| (start + l).min(plan.runs.len()));
    if opts.keep_trajectories {
        OutDir::prepare(&dir.path().join("trajectories"), true)?;
    }

    let bar = ProgressBar::new((end - start) as u64);
    if opts.quiet {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} runs  {per_sec}  eta {eta}")
            .expect("valid template"),
    );

    // Runs go in chunks: each chunk runs in parallel, then the table is rewritten. Within a
    // chunk, runs that can share the batched engine (same body layout, step, duration and
    // stopping; passive or feedback control; no trajectories kept) go through it in groups; its
    // results are bit for bit those of the one-body path, so the table does not depend on it.
    let chunk = chunk_len();
    let keep = opts.keep_trajectories.then_some(&dir);
    let mut next = start;
    // The first error of a run (a signal, a trajectory that could not be written): the rows
    // before it are kept, the table is written, and then it is reported.
    let mut stopped: Option<miette::Report> = None;
    // Inside a chunk the runs poll the signal's token: a chunk of long runs stops within
    // milliseconds, keeping the runs that finished before.
    let cancel = crate::signal::cancel();
    while next < end && stopped.is_none() {
        if let Err(e) = crate::signal::check() {
            stopped = Some(e.into());
            break;
        }
        let upto = (next + chunk).min(end);
        let results: Vec<Result<(usize, Vec<Vec<String>>)>> =
            groups(next, upto, opts.keep_trajectories)
                .into_par_iter()
                .map(|(a, b)| {
                    let rows = rows_at(&resolved[a..b], a, &plan, keep, Some(&cancel))?;
                    bar.inc(rows.len() as u64);
                    Ok((b - a, rows))
                })
                .collect();
        // Rows are kept in run order up to the first failed or stopped run: a resumed table is
        // a prefix.
        for r in results {
            match r {
                Ok((runs, group_rows)) if stopped.is_none() => {
                    let whole = group_rows.len() == runs;
                    rows.extend(group_rows);
                    if !whole {
                        stopped = Some(
                            crate::signal::Interrupted {
                                kept: String::new(),
                            }
                            .into(),
                        );
                    }
                }
                Ok(_) => {}
                Err(e) => {
                    stopped.get_or_insert(e);
                }
            }
        }
        next = upto;
        if let Err(e) = write_table(&dir, &header, &plan, &rows, false) {
            // The first error is the one to report (a full disk fails every write after it).
            stopped.get_or_insert(e);
            break;
        }
    }
    bar.finish_and_clear();
    if let Some(e) = stopped {
        let interrupted = e.downcast_ref::<crate::signal::Interrupted>().is_some();
        let kept = write_table(&dir, &header, &plan, &rows, true).is_ok();
        if interrupted && kept {
            return Err(crate::signal::Interrupted {
                kept: format!(
                    "the table in {} holds the {} finished runs of {}; continue with --resume",
                    dir.path().display(),
                    rows.len(),
                    plan.runs.len()
                ),
            }
            .into());
        }
        return Err(e);
    }
    write_table(&dir, &header, &plan, &rows, true)?;
    let done = rows.len();
    let total = plan.runs.len();
    if done < total {
        eprintln!(
            "stopped at --limit after {done} of {total} runs; the table in {} holds them; continue with --resume",
            dir.path().display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    if !opts.quiet {
        let diverged = rows
            .iter()
            .filter(|r| r[header.len() - 2] == "true")
            .count();
        say!(
            "{total} runs ({} now), {diverged} diverged; table in {}",
            done - start,
            dir.path().join("runs.csv").display()
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

/// A sweep read and planned: its base config, the swept axes and the values of every run.
///
/// Front ends other than the command line (the Python package) use it to get the same runs,
/// the same validation messages and the same table rows as `larvamech sweep`.
pub struct Sweep {
    file: std::path::PathBuf,
    text: String,
    base: toml::Table,
    plan: Plan,
}

impl Sweep {
    /// Reads a sweep from its text: a `run` config plus a `[sweep]` table. `file` names it in
    /// messages (and `text` is where they point).
    pub fn parse(file: &Path, text: &str) -> Result<Sweep> {
        let base: toml::Table = toml::from_str(text).map_err(|e| {
            miette!(
                "{}: {}",
                file.display(),
                crate::excerpt::shorten(e.message(), 400)
            )
        })?;
        Sweep::from_table(file, text, base)
    }

    /// A sweep from a parsed document that holds a `[sweep]` table; `file` and `text` are what
    /// messages name and point into (`text` may be empty).
    pub fn from_table(file: &Path, text: &str, base: toml::Table) -> Result<Sweep> {
        let (base, plan) = split(base, file)?;
        Ok(Sweep {
            file: file.to_path_buf(),
            text: text.to_string(),
            base,
            plan,
        })
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.plan.runs.len()
    }

    /// Whether the sweep has no run (never true of a planned sweep).
    pub fn is_empty(&self) -> bool {
        self.plan.runs.is_empty()
    }

    /// The columns of `runs.csv`: `run`, the swept paths, then the summary columns.
    pub fn header(&self) -> Vec<String> {
        header(&self.plan)
    }

    /// The config of run `k`, validated.
    pub fn resolve(&self, k: usize) -> Result<Resolved> {
        run_config(&self.base, &self.plan, k, &self.file, &self.text)
    }

    /// Runs `resolved` (the runs `first`, `first + 1`, ...) in parallel, grouped as
    /// `larvamech sweep` groups them, and returns their table rows in run order, calling
    /// `done(n)` as every `n` runs finish. The rows do not depend on the grouping or the thread
    /// count (the batched engine gives the one-body path's results bit for bit).
    pub fn rows(
        &self,
        first: usize,
        resolved: &[Resolved],
        keep: Option<&OutDir>,
        done: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<Vec<String>>> {
        let results: Vec<Result<Vec<Vec<String>>>> = groups(0, resolved.len(), keep.is_some())
            .into_par_iter()
            .map(|(a, b)| {
                let rows = rows_at(&resolved[a..b], first + a, &self.plan, keep, None)?;
                done((b - a) as u64);
                Ok(rows)
            })
            .collect();
        let mut rows = Vec::with_capacity(resolved.len());
        for r in results {
            rows.extend(r?);
        }
        Ok(rows)
    }
}
