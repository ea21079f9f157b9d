//! `larvamech sweep SWEEP.toml --out DIR`: many runs of one base config, one table row each.
//!
//! A sweep file is a `run` config plus a `[sweep]` table naming config paths and their values.
//! Runs are validated before any starts, executed in parallel in chunks, and the table is
//! rewritten atomically after every chunk, so an interrupted sweep (Ctrl-C, or `--limit`) leaves
//! a valid partial table that `--resume` continues. Rows are in run order and their text does
//! not depend on the thread count.

use crate::config::{Config, Resolved};
use crate::output::{OutDir, number};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use larvamech::{NoRecord, RunResult, Simulation, Termination, Trajectory};
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use rayon::prelude::*;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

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
struct Plan {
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
                        "sweep.\"{path}\".{key} = {other} is not allowed: must be a number"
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
                        "sweep.\"{path}\".num = {other} is not allowed: must be an integer from 1 to 10000000"
                    ));
                }
                None => return Err(miette!("sweep.\"{path}\" is a range and needs `num`")),
            };
            let scale = match range.get("scale") {
                None => "linear",
                Some(toml::Value::String(s)) if s == "linear" || s == "log" => s.as_str(),
                Some(other) => {
                    return Err(miette!(
                        "sweep.\"{path}\".scale = {other} is not allowed: expected \"linear\" or \"log\""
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
                "sweep.\"{path}\" = {other} is not allowed: give a list of values or a range table"
            ));
        }
    };
    Ok(Axis {
        path: path.to_string(),
        values,
    })
}

fn plan(sweep: &toml::Table) -> Result<Plan> {
    let mut mode = Mode::Grid;
    let mut axes = Vec::new();
    for (key, value) in sweep {
        if key == "mode" {
            mode = match value.as_str() {
                Some("grid") => Mode::Grid,
                Some("zip") => Mode::Zip,
                _ => {
                    return Err(miette!(
                        "sweep.mode = {value} is not allowed: expected \"grid\" or \"zip\""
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
    const MAX_RUNS: usize = 10_000_000;
    let count = match mode {
        Mode::Zip => axes[0].values.len(),
        Mode::Grid => axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .unwrap_or(usize::MAX),
    };
    if count > MAX_RUNS {
        return Err(miette!(
            "the sweep has {count} runs; at most {MAX_RUNS} are allowed: split it into several sweeps"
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
    Ok(Plan { axes, runs })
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
            .map(|(a, &i)| format!("{} = {}", a.path, a.values[i]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let config: Config = toml::Value::Table(t)
        .try_into()
        .map_err(|e: toml::de::Error| miette!("run {k} ({}): {}", describe(), e.message()))?;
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

/// The summary columns of every row, after `run` and the swept parameters.
const SUMMARY_COLUMNS: [&str; 17] = [
    "status",
    "t_end",
    "steps",
    "events",
    "movements",
    "rest_time",
    "centre_of_mass_displacement",
    "kinetic",
    "elastic",
    "viscous",
    "friction",
    "muscle_work",
    "drive_work",
    "initial_energy",
    "balance_error",
    "diverged",
    "divergence_time",
];

/// A finished run as table fields (text, exactly as written).
fn row_fields(k: usize, plan: &Plan, r: &RunResult) -> Vec<String> {
    let mut f = vec![k.to_string()];
    f.extend(
        plan.axes
            .iter()
            .zip(&plan.runs[k])
            .map(|(a, &i)| value_text(&a.values[i])),
    );
    let e = &r.energy;
    let (status, diverged, when) = match &r.termination {
        Termination::Completed => ("completed", "false", String::new()),
        Termination::AtRest => ("at_rest", "false", String::new()),
        Termination::Diverged(d) => ("diverged", "true", number(d.t)),
        Termination::TooManyEvents { .. } => ("too_many_events", "false", String::new()),
    };
    f.push(status.into());
    f.push(number(r.state.t));
    f.push(r.steps.to_string());
    f.push(r.events.to_string());
    f.push(r.movements().to_string());
    f.push(r.rest_time.map(number).unwrap_or_default());
    for v in [
        r.centre_of_mass_displacement,
        e.kinetic,
        e.elastic,
        e.viscous,
        e.friction,
        e.muscle_work,
        e.drive_work,
        e.initial,
        e.balance_error,
    ] {
        f.push(number(v));
    }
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

fn header(plan: &Plan) -> Vec<String> {
    std::iter::once("run".to_string())
        .chain(plan.axes.iter().map(|a| a.path.clone()))
        .chain(SUMMARY_COLUMNS.iter().map(|s| s.to_string()))
        .collect()
}

/// Rewrites `runs.csv`; with `parquet`, `runs.parquet` too (once per invocation: rewriting it
/// after every chunk would make a long sweep quadratic; `--resume` reads only the CSV).
fn write_table(dir: &OutDir, header: &[String], rows: &[Vec<String>], parquet: bool) -> Result<()> {
    dir.write_csv("runs.csv", header, rows)?;
    if parquet {
        crate::parquet_out::write_runs(dir, header, rows)?;
    }
    Ok(())
}

/// Rows already in `DIR/runs.csv`, checked against the plan.
fn existing_rows(dir: &Path, header: &[String], plan: &Plan) -> Result<Vec<Vec<String>>> {
    let path = dir.join("runs.csv");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut reader = csv::Reader::from_path(&path)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", path.display()))?;
    let found: Vec<String> = reader
        .headers()
        .into_diagnostic()?
        .iter()
        .map(String::from)
        .collect();
    if found != header {
        return Err(miette!(
            "{} has columns {found:?}, but this sweep writes {header:?}: it comes from another sweep",
            path.display()
        ));
    }
    let mut rows = Vec::new();
    for (k, record) in reader.records().enumerate() {
        let record = record.into_diagnostic()?;
        let fields: Vec<String> = record.iter().map(String::from).collect();
        let expected: Vec<String> = std::iter::once(k.to_string())
            .chain(
                plan.axes
                    .iter()
                    .zip(plan.runs.get(k).into_iter().flatten())
                    .map(|(a, &i)| value_text(&a.values[i])),
            )
            .collect();
        if k >= plan.runs.len() || fields[..expected.len()] != expected[..] {
            return Err(miette!(
                "row {k} of {} does not match run {k} of this sweep: it comes from another sweep",
                path.display()
            ));
        }
        rows.push(fields);
    }
    Ok(rows)
}

/// Runs a group on the batched engine, if it can share it.
fn batched(group: &[Resolved]) -> Option<Vec<RunResult>> {
    let first = group.first()?;
    let s = first.settings;
    if group.len() < 2 || group.iter().any(|r| r.settings != s) {
        return None;
    }
    let models: Vec<&larvamech::Model> = group.iter().map(|r| &r.model).collect();
    let controllers: Vec<&dyn larvamech::Controller> =
        group.iter().map(|r| r.controller.as_ref()).collect();
    let states: Vec<larvamech::State> = group.iter().map(|r| r.initial.clone()).collect();
    larvamech::batch::run_batch(&models, &controllers, &states, s).ok()
}

/// Runs one body on the one-body path, keeping its trajectory in `keep` if given.
fn single(r: &Resolved, k: usize, plan: &Plan, keep: Option<&OutDir>) -> Result<Vec<String>> {
    let sim = Simulation::new(
        &r.model,
        r.controller.as_ref(),
        r.initial.clone(),
        r.settings,
    )
    .map_err(|e| miette!("run {k}: {e}"))?;
    let result = if let Some(dir) = keep {
        let mut tr = Trajectory::new(&r.model);
        let result = sim.run(&mut tr);
        let traj_dir = OutDir::prepare(&dir.path().join("trajectories"), true)?;
        crate::run_cmd::write_npz_named(&traj_dir, &format!("run_{k:06}.npz"), &tr)?;
        result
    } else {
        sim.run(&mut NoRecord)
    };
    Ok(row_fields(k, plan, &result))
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
        let base: toml::Table =
            toml::from_str(text).map_err(|e| miette!("{}: {}", file.display(), e.message()))?;
        Sweep::from_table(file, text, base)
    }

    /// A sweep from a parsed document that holds a `[sweep]` table; `file` and `text` are what
    /// messages name and point into (`text` may be empty).
    pub fn from_table(file: &Path, text: &str, mut base: toml::Table) -> Result<Sweep> {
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

    /// Runs `resolved` (the runs `first`, `first + 1`, ...) in parallel and returns their table
    /// rows in run order, calling `done(n)` as every `n` runs finish. Runs that can share the
    /// batched engine (same body layout, step, duration and stopping; passive or feedback
    /// control; no trajectories kept) go through it in groups; its results are bit for bit those
    /// of the one-body path, so the rows do not depend on the grouping or the thread count.
    pub fn rows(
        &self,
        first: usize,
        resolved: &[Resolved],
        keep: Option<&OutDir>,
        done: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<Vec<String>>> {
        let n = resolved.len();
        let groups: Vec<(usize, usize)> = if keep.is_some() {
            (0..n).map(|k| (k, k + 1)).collect()
        } else {
            (0..n)
                .step_by(GROUP)
                .map(|k| (k, (k + GROUP).min(n)))
                .collect()
        };
        let results: Vec<Result<Vec<Vec<String>>>> = groups
            .into_par_iter()
            .map(|(a, b)| {
                let group = &resolved[a..b];
                let rows = match batched(group) {
                    Some(results) => results
                        .iter()
                        .enumerate()
                        .map(|(i, r)| row_fields(first + a + i, &self.plan, r))
                        .collect(),
                    None => group
                        .iter()
                        .enumerate()
                        .map(|(i, r)| single(r, first + a + i, &self.plan, keep))
                        .collect::<Result<Vec<_>>>()?,
                };
                done((b - a) as u64);
                Ok(rows)
            })
            .collect();
        let mut rows = Vec::with_capacity(n);
        for r in results {
            rows.extend(r?);
        }
        Ok(rows)
    }
}

/// Runs per group on the batched engine: four chunks' worth, so that the engine can refill a
/// lane whose body came to rest with the next body of its group.
const GROUP: usize = 4 * larvamech::batch::LANES;

/// Runs the sweep.
pub fn sweep(opts: Options<'_>) -> Result<ExitCode> {
    let text = std::fs::read_to_string(opts.file)
        .map_err(|e| miette!("cannot read the sweep file {}: {e}", opts.file.display()))?;
    let sweep = Sweep::parse(opts.file, &text)?;
    // Validate every run before starting any.
    let resolved: Vec<Resolved> = (0..sweep.len())
        .map(|k| sweep.resolve(k))
        .collect::<Result<_>>()?;

    if opts.keep_trajectories {
        for r in &resolved {
            crate::run_cmd::check_recording_size(r)?;
        }
    }
    let header = sweep.header();
    let dir = OutDir::prepare(opts.out, opts.force || opts.resume)?;
    let mut rows = if opts.resume {
        existing_rows(dir.path(), &header, &sweep.plan)?
    } else {
        Vec::new()
    };
    let start = rows.len();
    let end = opts
        .limit
        .map_or(sweep.len(), |l| (start + l).min(sweep.len()));
    if opts.keep_trajectories {
        std::fs::create_dir_all(dir.path().join("trajectories")).into_diagnostic()?;
    }

    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // A second handler cannot be installed; then Ctrl-C simply ends the process, and the
        // table on disk is still the last complete one.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let bar = ProgressBar::new((end - start) as u64);
    if opts.quiet {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} runs  {per_sec}  eta {eta}")
            .expect("valid template"),
    );

    // Runs go in chunks: each chunk runs in parallel (`Sweep::rows`), then the table is
    // rewritten.
    let chunk = 2 * GROUP * rayon::current_num_threads().max(1);
    let keep = opts.keep_trajectories.then_some(&dir);
    let mut next = start;
    while next < end && !interrupted.load(Ordering::SeqCst) {
        let upto = (next + chunk).min(end);
        rows.extend(sweep.rows(next, &resolved[next..upto], keep, &|n| bar.inc(n))?);
        next = upto;
        write_table(&dir, &header, &rows, false)?;
    }
    bar.finish_and_clear();
    write_table(&dir, &header, &rows, true)?;
    let done = rows.len();
    let total = sweep.len();
    if done < total {
        let why = if interrupted.load(Ordering::SeqCst) {
            "interrupted"
        } else {
            "stopped at --limit"
        };
        eprintln!(
            "{why} after {done} of {total} runs; the table in {} holds them; continue with --resume",
            dir.path().display()
        );
        return Ok(if interrupted.load(Ordering::SeqCst) {
            ExitCode::from(130)
        } else {
            ExitCode::SUCCESS
        });
    }
    if !opts.quiet {
        let diverged = rows
            .iter()
            .filter(|r| r[header.len() - 2] == "true")
            .count();
        println!(
            "{total} runs ({} now), {diverged} diverged; table in {}",
            done - start,
            dir.path().join("runs.csv").display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
