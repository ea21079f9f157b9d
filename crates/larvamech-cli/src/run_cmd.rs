//! `larvamech run CONFIG --out DIR`: one simulation, its summary and its trajectory.

use crate::config::{Config, Resolved};
use crate::output::OutDir;
use crate::say;
use larvamech::{RunResult, Simulation, Termination, Trajectory};
use miette::{IntoDiagnostic, Result};
use ndarray::{Array1, Array2};
use serde_json::json;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// Runs the config at `config_path` and writes its results into `out`.
pub fn run(config_path: &Path, out: &Path, force: bool, quiet: bool) -> Result<ExitCode> {
    let (config, text) = Config::load(config_path)?;
    let resolved = config.resolve(config_path, &text)?;
    check_recording_size(&resolved)?;
    // Refuse a non-empty directory before spending time on the run.
    let dir = OutDir::prepare(out, force)?;

    let Resolved {
        config,
        model,
        controller,
        initial,
        settings,
    } = resolved;
    let mut trajectory = Trajectory::new(&model);
    // The signal's token stops the run within a few thousand steps (results are the same bits
    // with a token that is never set).
    let result = Simulation::new(&model, controller.as_ref(), initial, settings)
        .map_err(|e| miette::miette!("{e}"))?
        .with_cancel(crate::signal::cancel())
        .run(&mut trajectory);

    // Stopped by a signal: nothing of this run is complete, so nothing is written.
    if matches!(result.termination, Termination::Cancelled) {
        return Err(crate::signal::Interrupted {
            kept: String::new(),
        }
        .into());
    }
    crate::signal::check()?;
    // Each file is atomic; the set is made recognisable instead: an old summary.json goes
    // first and the new one comes last (`write_outputs`), so a directory with a summary.json
    // holds one run's files, and one without it (a write failed, or a signal came) holds no
    // complete run.
    dir.remove("summary.json")?;
    write_outputs(&dir, &config, &result, &trajectory)?;

    match &result.termination {
        Termination::Diverged(d) => {
            eprintln!("error: {d}");
            eprintln!(
                "the results up to the last finite state are in {}",
                dir.path().display()
            );
            Ok(ExitCode::from(3))
        }
        Termination::TooManyEvents { t, events } => {
            eprintln!(
                "error: the exact integrator stopped at t = {t} after {events} events (run.max_events = {}, or a chattering contact: events without time advancing)",
                settings.max_events
            );
            eprintln!(
                "the results up to t = {t} are in {}; raise run.max_events, or use scheme = \"symplectic\"",
                dir.path().display()
            );
            Ok(ExitCode::from(3))
        }
        _ => {
            if !quiet {
                print_report(&result, dir.path())?;
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The trajectory is kept in memory and written three times (CSV, tensions, NPZ): refuse a
/// recording that could not fit, before running.
pub fn check_recording_size(r: &Resolved) -> Result<()> {
    const LIMIT: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;
    let s = &r.settings;
    let samples = (s.steps() / s.record_every) as f64 + 2.0;
    let per_sample = 1 + 2 * r.model.nodes() + r.model.segments().len();
    let bytes = samples * per_sample as f64 * 8.0;
    if bytes > LIMIT {
        return Err(miette::miette!(
            "run.record_every = {} is not allowed here: it would record {samples:.3e} samples, about {:.1} GiB in memory (the limit is 4 GiB); raise run.record_every or shorten run.t_end",
            s.record_every,
            bytes / 1024f64.powi(3)
        ));
    }
    Ok(())
}

fn print_report(r: &RunResult, dir: &Path) -> Result<()> {
    let how = match r.termination {
        Termination::AtRest => "stopped at rest",
        _ => "completed",
    };
    if r.events > 0 {
        say!(
            "run {how} at t = {} after {} closed-form spans and {} events",
            r.state.t,
            r.steps,
            r.events
        )?;
    } else {
        say!("run {how} at t = {} after {} steps", r.state.t, r.steps)?;
    }
    say!(
        "  movements: {} in all, per node {:?}",
        r.movements(),
        r.movements_per_node
    )?;
    match r.rest_time {
        Some(t) => say!("  at rest since t = {t}")?,
        None => say!("  not at rest at the end")?,
    }
    say!(
        "  centre of mass moved {:+.6}",
        r.centre_of_mass_displacement
    )?;
    let e = &r.energy;
    say!(
        "  energy: K = {:.6}, U = {:.6}, viscous {:.6}, friction {:.6}, muscle work {:.6}, drive work {:.6}, initial {:.6}",
        e.kinetic,
        e.elastic,
        e.viscous,
        e.friction,
        e.muscle_work,
        e.drive_work,
        e.initial
    )?;
    say!("  ledger balance error {:.3e} (relative)", e.balance_error)?;
    say!("results in {}", dir.display())
}

/// Writes a run's files into `dir`: `summary.json`, `trajectory.csv`, `tensions.csv` and
/// `trajectory.npz` (also what `larvamech serve` offers for download).
pub fn write_outputs(
    dir: &OutDir,
    config: &Config,
    result: &RunResult,
    trajectory: &Trajectory,
) -> Result<()> {
    write_trajectory_csv(dir, trajectory)?;
    write_tensions_csv(dir, trajectory)?;
    write_npz(dir, trajectory)?;
    // Last: its presence says the directory holds one whole run.
    write_summary(dir, config, result, trajectory.len())
}

fn write_summary(dir: &OutDir, config: &Config, r: &RunResult, samples: usize) -> Result<()> {
    let summary = summary(config, r, samples);
    dir.write_atomic("summary.json", |f| {
        serde_json::to_writer_pretty(&mut *f, &summary).into_diagnostic()?;
        writeln!(f).into_diagnostic()
    })?;
    Ok(())
}

/// The document written as `summary.json`: how the run ended, its counts, its energy ledger and
/// the config as resolved (`samples` is the number of recorded samples).
pub fn summary(config: &Config, r: &RunResult, samples: usize) -> serde_json::Value {
    let e = &r.energy;
    let (status, divergence) = match &r.termination {
        Termination::Completed => ("completed", serde_json::Value::Null),
        Termination::AtRest => ("at_rest", serde_json::Value::Null),
        Termination::Diverged(d) => (
            "diverged",
            json!({
                "t": d.t,
                "node": d.node,
                "quantity": match d.quantity {
                    larvamech::Quantity::Position => "x",
                    _ => "v",
                },
                "message": d.to_string(),
            }),
        ),
        Termination::TooManyEvents { .. } => ("too_many_events", serde_json::Value::Null),
        _ => ("cancelled", serde_json::Value::Null),
    };
    let event_limit = match &r.termination {
        Termination::TooManyEvents { t, events } => json!({ "t": t, "events": events }),
        _ => serde_json::Value::Null,
    };
    json!({
        "program": "larvamech",
        "version": larvamech::VERSION,
        "status": status,
        "divergence": divergence,
        "event_limit": event_limit,
        "t_end": r.state.t,
        "scheme": config.run.scheme.name(),
        "steps": r.steps,
        "events": r.events,
        "samples": samples,
        "x_final": r.state.x,
        "v_final": r.state.v,
        "movements": r.movements(),
        "movements_per_node": r.movements_per_node,
        "rest_time": r.rest_time,
        "centre_of_mass_displacement": r.centre_of_mass_displacement,
        "energy": {
            "kinetic": e.kinetic,
            "elastic": e.elastic,
            "viscous": e.viscous,
            "friction": e.friction,
            "muscle_work": e.muscle_work,
            "drive_work": e.drive_work,
            "initial": e.initial,
            "residual": e.residual,
            "balance_error": e.balance_error,
        },
        "config": config,
    })
}

fn write_trajectory_csv(dir: &OutDir, tr: &Trajectory) -> Result<()> {
    let n = tr.nodes;
    let mut header = vec!["t".to_string()];
    header.extend((0..n).map(|i| format!("x{i}")));
    header.extend((0..n).map(|i| format!("v{i}")));
    write_csv(dir, "trajectory.csv", &header, tr.len(), |k, row| {
        row.push(tr.t[k]);
        row.extend_from_slice(tr.x_at(k));
        row.extend_from_slice(tr.v_at(k));
    })
}

fn write_tensions_csv(dir: &OutDir, tr: &Trajectory) -> Result<()> {
    let mut header = vec!["t".to_string()];
    header.extend((0..tr.segments).map(|j| format!("u{j}")));
    write_csv(dir, "tensions.csv", &header, tr.len(), |k, row| {
        row.push(tr.t[k]);
        row.extend_from_slice(tr.u_at(k));
    })
}

/// Writes `rows` numeric rows, each filled by `fill(k, row)`, in shortest round-trip form
/// (`crate::output::number`): exact and deterministic.
fn write_csv(
    dir: &OutDir,
    name: &str,
    header: &[String],
    rows: usize,
    fill: impl Fn(usize, &mut Vec<f64>),
) -> Result<()> {
    let mut row = Vec::with_capacity(header.len());
    let records = (0..rows).map(|k| {
        row.clear();
        fill(k, &mut row);
        row.iter()
            .map(|&v| crate::output::number(v))
            .collect::<Vec<_>>()
    });
    dir.write_csv(name, header, records)?;
    Ok(())
}

fn write_npz(dir: &OutDir, tr: &Trajectory) -> Result<()> {
    write_npz_named(dir, "trajectory.npz", tr)
}

/// Writes a trajectory as `name` (arrays `t`, `x`, `v`, `u`) into `dir`.
pub fn write_npz_named(dir: &OutDir, name: &str, tr: &Trajectory) -> Result<()> {
    let t_len = tr.len();
    let shape = |cols: usize, data: &[f64]| {
        Array2::from_shape_vec((t_len, cols), data.to_vec()).into_diagnostic()
    };
    let t = Array1::from_vec(tr.t.clone());
    let x = shape(tr.nodes, &tr.x)?;
    let v = shape(tr.nodes, &tr.v)?;
    let u = shape(tr.segments, &tr.u)?;
    dir.write_atomic(name, |f| {
        let mut npz = ndarray_npy::NpzWriter::new_compressed(f);
        npz.add_array("t", &t).into_diagnostic()?;
        npz.add_array("x", &x).into_diagnostic()?;
        npz.add_array("v", &v).into_diagnostic()?;
        npz.add_array("u", &u).into_diagnostic()?;
        npz.finish().into_diagnostic()?;
        Ok(())
    })?;
    Ok(())
}
