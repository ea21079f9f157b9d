//! `larvamech reproduce [FIGURE...]`: regenerate the paper's figures, check its claims, write a
//! report.

use crate::output::OutDir;
use crate::plot;
use crate::say;
use base64::Engine;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use larvamech_experiments::{Error, Figure, ReproduceParams, Reproduction, Table, figure_ids};
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde_json::json;
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Options of `reproduce`.
pub struct Options<'a> {
    /// Figures to regenerate (all if empty).
    pub figures: &'a [String],
    /// Output directory.
    pub out: &'a Path,
    /// Write into a non-empty directory.
    pub force: bool,
    /// No progress or summary.
    pub quiet: bool,
    /// `name=value` overrides.
    pub set: &'a [String],
    /// A TOML file of `name = value` overrides.
    pub params_file: Option<&'a Path>,
}

/// Resolves the parameters from a file and `--set` overrides, each checked against its range as
/// it is read, then all of them against each other: before any work starts.
fn resolve_params(opts: &Options<'_>) -> Result<ReproduceParams> {
    let mut params = ReproduceParams::default();
    if let Some(path) = opts.params_file {
        let text = std::fs::read_to_string(path)
            .map_err(|e| miette!("cannot read the parameter file {}: {e}", path.display()))?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| {
            miette!(
                "{}: {}",
                path.display(),
                crate::excerpt::shorten(e.message(), 400)
            )
        })?;
        for (name, value) in table {
            let text = match value {
                toml::Value::Float(v) => v.to_string(),
                toml::Value::Integer(v) => v.to_string(),
                toml::Value::String(v) => v,
                other => {
                    return Err(miette!(
                        "{}: {name} = {other} is not allowed: parameters are numbers, or a scheme name",
                        path.display()
                    ));
                }
            };
            params
                .set(&name, &text)
                .map_err(|e| miette!("{}: {e}", path.display()))?;
        }
    }
    for pair in opts.set {
        let (name, value) = pair.split_once('=').ok_or_else(|| {
            miette!(
                "--set {pair} is not allowed: write --set name=value, e.g. --set fig7_window=40"
            )
        })?;
        params
            .set(name.trim(), value)
            .map_err(|e| miette!("--set: {e}"))?;
    }
    params.validate().map_err(|e| miette!("{e}"))?;
    Ok(params)
}

/// `larvamech convergence`: the convergence study alone, from its three flags
/// `(--dt-max, --dt-min, --t-end)`. Errors name the flags, not the parameters behind them.
pub fn convergence(
    out: &Path,
    force: bool,
    quiet: bool,
    flags: (f64, f64, f64),
) -> Result<ExitCode> {
    convergence_cancellable(out, force, quiet, flags, crate::signal::flag())
}

/// [`convergence`], stopping once `cancel` is set, as [`reproduce_cancellable`] does.
pub fn convergence_cancellable(
    out: &Path,
    force: bool,
    quiet: bool,
    (dt_max, dt_min, t_end): (f64, f64, f64),
    cancel: &AtomicBool,
) -> Result<ExitCode> {
    const FLAGS: [(&str, &str); 3] = [
        ("convergence_dt_max", "--dt-max"),
        ("convergence_dt_min", "--dt-min"),
        ("convergence_t_end", "--t-end"),
    ];
    let as_flags = |e: larvamech::ParamError| {
        let text = FLAGS
            .iter()
            .fold(e.to_string(), |t, (name, flag)| t.replace(name, flag));
        miette!("{text}")
    };
    let mut params = ReproduceParams::default();
    for ((name, _), value) in FLAGS.iter().zip([dt_max, dt_min, t_end]) {
        // `{:?}` writes the value as given (1e-5, not 0.00001).
        params.set(name, &format!("{value:?}")).map_err(as_flags)?;
    }
    params.validate().map_err(as_flags)?;
    produce(&["convergence"], &params, out, force, quiet, cancel)
}

/// Runs the reproduction, stopped by SIGINT/SIGTERM (`crate::signal`).
pub fn reproduce(opts: Options<'_>) -> Result<ExitCode> {
    reproduce_cancellable(opts, crate::signal::flag())
}

/// Runs the reproduction, stopping within about a second once `cancel` is set (e.g. by a
/// SIGINT handler): the figures finished so far stay written, each whole; no claims or report
/// are written, and the command exits 130 (`crate::signal::EXIT_INTERRUPTED`).
pub fn reproduce_cancellable(opts: Options<'_>, cancel: &AtomicBool) -> Result<ExitCode> {
    let known = figure_ids();
    for f in opts.figures {
        if !known.contains(&f.as_str()) {
            return Err(miette!(
                "unknown figure `{f}`: expected one of {}",
                known.join(", ")
            ));
        }
    }
    let selected: Vec<&str> = if opts.figures.is_empty() {
        known.clone()
    } else {
        known
            .iter()
            .copied()
            .filter(|id| opts.figures.iter().any(|f| f == id))
            .collect()
    };
    let params = resolve_params(&opts)?;
    produce(&selected, &params, opts.out, opts.force, opts.quiet, cancel)
}

/// Computes, draws and writes the `selected` figures, then the claims and the report.
fn produce(
    selected: &[&str],
    params: &ReproduceParams,
    out: &Path,
    force: bool,
    quiet: bool,
    cancel: &AtomicBool,
) -> Result<ExitCode> {
    let dir = OutDir::prepare(out, force)?;
    // The report and claims come last and describe every figure beside them: old ones go first.
    for old in ["report.html", "report.md", "claims.json"] {
        dir.remove(old)?;
    }

    let bar = ProgressBar::new(selected.len() as u64);
    if quiet {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}")
            .expect("valid template"),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(200));

    let started = Instant::now();
    let mut figures = Vec::new();
    let mut timings = Vec::new();
    // One reproduction for every figure of the command: figures share their common runs.
    let reproduction = Reproduction::new();
    for id in selected {
        if cancel.load(Ordering::Relaxed) {
            bar.finish_and_clear();
            return Err(interrupted_after(&figures, dir.path()).into());
        }
        bar.set_message(format!("computing {id}"));
        let t0 = Instant::now();
        let fig = match reproduction.run_figure(id, params, cancel) {
            Ok(fig) => fig,
            Err(Error::Cancelled) => {
                bar.finish_and_clear();
                return Err(interrupted_after(&figures, dir.path()).into());
            }
            Err(e) => return Err(miette!("{id}: {e}")),
        };
        let compute = t0.elapsed().as_secs_f64();
        bar.set_message(format!("drawing {id}"));
        write_figure(&dir, &fig)?;
        timings.push((
            id.to_string(),
            compute,
            t0.elapsed().as_secs_f64() - compute,
        ));
        figures.push(fig);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if cancel.load(Ordering::Relaxed) {
        return Err(interrupted_after(&figures, dir.path()).into());
    }
    let elapsed = started.elapsed().as_secs_f64();

    write_claims(&dir, &figures)?;
    write_report(&dir, &figures, params, &timings, elapsed)?;
    if !quiet {
        let claims: Vec<_> = figures.iter().flat_map(|f| &f.claims).collect();
        say!(
            "{} figure(s) in {:.1} s; {} of {} claims confirmed",
            figures.len(),
            elapsed,
            claims.iter().filter(|c| c.holds).count(),
            claims.len()
        )?;
        for c in claims {
            say!(
                "  [{}] {}: {}",
                if c.holds { "holds" } else { "fails" },
                c.id,
                c.measured
            )?;
        }
        if let [only] = &figures[..] {
            say!("  {}", only.comparison)?;
        }
        say!("report: {}", dir.path().join("report.html").display())?;
    }
    Ok(ExitCode::SUCCESS)
}

/// What an interrupted reproduction keeps: the figures finished (each directory whole), but no
/// report or claims, which would describe a reproduction that did not happen.
fn interrupted_after(figures: &[Figure], dir: &Path) -> crate::signal::Interrupted {
    let kept = if figures.is_empty() {
        "no figure was finished".to_string()
    } else {
        format!(
            "finished figures kept in {}: {} (no report or claims.json: run again for them)",
            dir.display(),
            figures
                .iter()
                .map(|f| f.id.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    crate::signal::Interrupted { kept }
}

fn write_figure(dir: &OutDir, fig: &Figure) -> Result<()> {
    let sub = dir.path().join(&fig.id);
    std::fs::create_dir_all(&sub)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", sub.display()))?;
    let sub_dir = OutDir::prepare(&sub, true)?;
    for table in &fig.tables {
        write_table(&sub_dir, table)?;
    }
    // Draw into temporary names, then rename: a figure appears whole or not at all.
    let tmp = crate::output::temp_prefix();
    let svg_tmp = sub.join(format!("{tmp}{}.svg", fig.id));
    let png_tmp = sub.join(format!("{tmp}{}.png", fig.id));
    let drawn = plot::draw(fig, &svg_tmp, &png_tmp);
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&svg_tmp);
        let _ = std::fs::remove_file(&png_tmp);
        return Err(e);
    }
    std::fs::rename(&svg_tmp, sub.join(format!("{}.svg", fig.id))).into_diagnostic()?;
    std::fs::rename(&png_tmp, sub.join(format!("{}.png", fig.id))).into_diagnostic()?;
    Ok(())
}

fn write_table(dir: &OutDir, table: &Table) -> Result<()> {
    let rows = table.rows.iter().enumerate().map(|(r, row)| {
        row.iter()
            .enumerate()
            .map(
                |(c, &v)| match table.text.iter().find(|(col, _)| *col == c) {
                    Some((_, cells)) => cells[r].clone(),
                    None => crate::output::number(v),
                },
            )
            .collect::<Vec<_>>()
    });
    // Not stopped by a signal (milliseconds): a computed figure is written whole.
    dir.write_csv_always(&format!("{}.csv", table.name), &table.columns, rows)?;
    Ok(())
}

fn write_claims(dir: &OutDir, figures: &[Figure]) -> Result<()> {
    let claims: Vec<_> = figures
        .iter()
        .flat_map(|f| {
            f.claims.iter().map(move |c| {
                json!({"id": c.id, "figure": f.id, "statement": c.statement, "measured": c.measured, "holds": c.holds, "readings": crate::readings_view::json(c)})
            })
        })
        .collect();
    dir.write_atomic("claims.json", |f| {
        serde_json::to_writer_pretty(&mut *f, &json!({ "claims": claims })).into_diagnostic()?;
        writeln!(f).into_diagnostic()
    })?;
    Ok(())
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn write_report(
    dir: &OutDir,
    figures: &[Figure],
    params: &ReproduceParams,
    timings: &[(String, f64, f64)],
    elapsed: f64,
) -> Result<()> {
    let mut html = String::new();
    let mut md = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>larvamech: reproduction of Ross, Lagogiannis &amp; Webb</title>\n<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}}img{{max-width:100%;border:1px solid #ddd}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:4px 8px;vertical-align:top;text-align:left}}.holds{{color:#1a7f37;font-weight:bold}}.fails{{color:#b42318;font-weight:bold}}code{{background:#f4f4f4;padding:0 3px}}</style></head><body>\n<h1>Reproduction of Ross, Lagogiannis &amp; Webb</h1>\n<p><em>A model of larval biomechanics reveals exploitable passive properties for efficient locomotion</em>, regenerated by larvamech {}.</p>\n",
        larvamech::VERSION
    );
    let _ = writeln!(
        md,
        "# Reproduction of Ross, Lagogiannis & Webb\n\nRegenerated by larvamech {}.\n",
        larvamech::VERSION
    );
    for fig in figures {
        let png = std::fs::read(dir.path().join(&fig.id).join(format!("{}.png", fig.id)))
            .into_diagnostic()?;
        let b64 = base64::engine::general_purpose::STANDARD.encode(png);
        let _ = write!(
            html,
            "<h2 id=\"{}\">{}: {}</h2>\n<img alt=\"{}\" src=\"data:image/png;base64,{}\">\n",
            fig.id,
            fig.id,
            html_escape(&fig.title),
            fig.id,
            b64
        );
        let _ = write!(
            html,
            "<p><strong>Caption.</strong> {}</p>\n<p><strong>Compared with the paper.</strong> {}</p>\n<table><tr><th>parameter</th><th>value</th></tr>",
            html_escape(&fig.caption),
            html_escape(&fig.comparison)
        );
        let _ = writeln!(
            md,
            "## {}: {}\n\n![{}]({}/{}.png)\n\n**Caption.** {}\n\n**Compared with the paper.** {}\n\n| parameter | value |\n|---|---|",
            fig.id, fig.title, fig.id, fig.id, fig.id, fig.caption, fig.comparison
        );
        for (k, v) in &fig.parameters {
            let _ = write!(
                html,
                "<tr><td>{}</td><td>{}</td></tr>",
                html_escape(k),
                html_escape(v)
            );
            let _ = writeln!(md, "| {k} | {v} |");
        }
        html.push_str("</table>\n");
        let files: Vec<String> = fig
            .tables
            .iter()
            .map(|t| format!("{}/{}.csv", fig.id, t.name))
            .collect();
        let _ = writeln!(
            html,
            "<p>Data: {}</p>",
            files
                .iter()
                .map(|f| format!("<code>{f}</code>"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(
            md,
            "\nData: {}\n",
            files
                .iter()
                .map(|f| format!("`{f}`"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    html.push_str("<h2 id=\"claims\">Claims</h2>\n<p>The verdict is for the default reading; the last column says under which readings of the paper (the open choices, by their <code>--set</code> names) the claim holds and under which it fails (every reading's numbers are in <code>claims.json</code>).</p>\n<table><tr><th>claim</th><th>figure</th><th>measured</th><th>verdict</th><th>under every reading</th></tr>\n");
    let _ = writeln!(
        md,
        "## Claims\n\nThe verdict is for the default reading; the last column says under which readings of the paper (the open choices, by their `--set` names) the claim holds and under which it fails (every reading's numbers are in `claims.json`).\n\n| claim | figure | measured | verdict | under every reading |\n|---|---|---|---|---|"
    );
    for fig in figures {
        for c in &fig.claims {
            let verdict = if c.holds { "holds" } else { "not confirmed" };
            let readings = crate::readings_view::summary(c);
            let _ = writeln!(
                html,
                "<tr><td>{}</td><td><a href=\"#{}\">{}</a></td><td>{}</td><td class=\"{}\">{}</td><td>{}</td></tr>",
                html_escape(&c.statement),
                fig.id,
                fig.id,
                html_escape(&c.measured),
                if c.holds { "holds" } else { "fails" },
                verdict,
                html_escape(&readings)
            );
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} |",
                c.statement,
                fig.id,
                c.measured.replace('|', "/"),
                verdict,
                readings.replace('|', "/")
            );
        }
    }
    html.push_str("</table>\n<h2 id=\"provenance\">Provenance</h2>\n");
    let _ = write!(
        html,
        "<p>larvamech {}, {} worker thread(s), {:.1} s in all.</p>\n<table><tr><th>figure</th><th>compute (s)</th><th>draw (s)</th></tr>",
        larvamech::VERSION,
        rayon::current_num_threads(),
        elapsed
    );
    let _ = writeln!(
        md,
        "## Provenance\n\nlarvamech {}, {} worker thread(s), {:.1} s in all.\n\n| figure | compute (s) | draw (s) |\n|---|---|---|",
        larvamech::VERSION,
        rayon::current_num_threads(),
        elapsed
    );
    for (id, c, d) in timings {
        let _ = write!(html, "<tr><td>{id}</td><td>{c:.2}</td><td>{d:.2}</td></tr>");
        let _ = writeln!(md, "| {id} | {c:.2} | {d:.2} |");
    }
    html.push_str("</table>\n<h3>Parameters (defaults unless overridden)</h3>\n<table><tr><th>name</th><th>value</th><th>allowed</th><th>meaning</th></tr>");
    let _ = writeln!(
        md,
        "\n### Parameters (defaults unless overridden)\n\n| name | value | allowed | meaning |\n|---|---|---|---|"
    );
    for (name, value, doc) in params.entries() {
        let allowed = ReproduceParams::allowed(name).map_or(String::new(), |a| a.to_string());
        let _ = write!(
            html,
            "<tr><td><code>{name}</code></td><td>{value}</td><td>{}</td><td>{}</td></tr>",
            html_escape(&allowed),
            html_escape(doc)
        );
        let _ = writeln!(md, "| `{name}` | {value} | {allowed} | {doc} |");
    }
    html.push_str("</table>\n</body></html>\n");
    dir.write_atomic("report.html", |f| {
        f.write_all(html.as_bytes()).into_diagnostic()
    })?;
    dir.write_atomic("report.md", |f| {
        f.write_all(md.as_bytes()).into_diagnostic()
    })?;
    Ok(())
}
