//! `larvamech`: the command-line front end of the larvamech library.
//!
//! Thin by design: arguments are parsed here, configs are read and resolved into the library's
//! validated nouns in `larvamech_cli::config`, results are written by `larvamech_cli::output`; all physics is in the
//! `larvamech` crate.

use clap::{Parser, Subcommand};
#[cfg(feature = "serve")]
use larvamech_cli::serve;
use larvamech_cli::{modes_cmd, reproduce_cmd, run_cmd, signal, sweep_cmd};
use std::path::PathBuf;
use std::process::ExitCode;

/// Simulate how Drosophila larvae crawl (Ross, Lagogiannis & Webb's model).
#[derive(Debug, Parser)]
#[command(name = "larvamech", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one simulation from a TOML config and write its results into a directory.
    Run {
        /// The config file (see examples/).
        config: PathBuf,
        /// Where to write summary.json, trajectory.csv, trajectory.npz and tensions.csv.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Write into DIR even if it exists and is not empty (same-named files are replaced).
        #[arg(long)]
        force: bool,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run many simulations of one base config, varying parameters; one table row per run.
    Sweep {
        /// The sweep file: a `run` config plus a [sweep] table (see examples/).
        file: PathBuf,
        /// Where to write runs.csv and runs.parquet.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Write into DIR even if it exists and is not empty.
        #[arg(long)]
        force: bool,
        /// Continue a partial sweep whose table is in DIR.
        #[arg(long)]
        resume: bool,
        /// Also write one trajectory per run, DIR/trajectories/run_NNNNNN.npz.
        #[arg(long)]
        keep_trajectories: bool,
        /// Run at most N runs now; the rest is left for --resume.
        #[arg(long, value_name = "N")]
        limit: Option<usize>,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Regenerate the paper's figures (all, or the ones named), check its claims, write a report.
    Reproduce {
        /// Figures to regenerate, e.g. fig5a fig7b (default: all).
        figures: Vec<String>,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out")]
        out: PathBuf,
        /// Write into DIR even if it exists and is not empty.
        #[arg(long)]
        force: bool,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
        /// Override a parameter, e.g. --set fig7_window=60 (repeatable; see the report for names).
        #[arg(long, value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// A TOML file of `name = value` parameter overrides.
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
    },
    /// Measure how forward and semi-implicit Euler converge to the exact solution (the paper's
    /// Fig. 4A and Fig. 6 cases): errors of the final state, the movement count and the energy
    /// ledger against dt, with the observed orders and the paper's 1 % test.
    Convergence {
        /// Output directory (report.html, claims.json, convergence/{png,svg,csv}).
        #[arg(long, value_name = "DIR", default_value = "out/convergence_study")]
        out: PathBuf,
        /// Write into DIR even if it exists and is not empty.
        #[arg(long)]
        force: bool,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
        /// Largest time step (steps run 1, 2, 5 per decade).
        #[arg(long, default_value_t = 1e-1)]
        dt_max: f64,
        /// Smallest time step.
        #[arg(long, default_value_t = 1e-5)]
        dt_min: f64,
        /// Duration of every run (the final state is compared at this time).
        #[arg(long, default_value_t = 40.0)]
        t_end: f64,
    },
    /// Print the normal modes (angular frequencies and shapes) of a body.
    Modes {
        /// Node count N.
        #[arg(long, default_value_t = 11)]
        nodes: usize,
        /// ring (default: its modes have the closed form 2 sin(πk/N)), rigid, open or
        /// ring-passive-link (the same modes as ring).
        #[arg(long, default_value = "ring")]
        topology: larvamech::Topology,
        /// Nodes held at rest, e.g. --pinned 0,5.
        #[arg(long, value_delimiter = ',')]
        pinned: Vec<usize>,
        /// Print {"omega": [...], "shapes": [[...], ...]} instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Serve the explorer: a page to watch a run, change the body and sweep parameters, and its
    /// JSON API (loopback only unless --bind says otherwise).
    #[cfg(feature = "serve")]
    Serve(serve::Options),
}

fn main() -> ExitCode {
    // Long messages stay on one line, so that they can be searched for and tested.
    let _ = miette::set_hook(Box::new(|_| {
        Box::new(miette::MietteHandlerOpts::new().wrap_lines(false).build())
    }));
    let cli = Cli::parse();
    // The server handles Ctrl-C itself (graceful shutdown on its async runtime); every other
    // command polls the flag of `signal`.
    #[cfg(feature = "serve")]
    let serving = matches!(cli.command, Command::Serve(_));
    #[cfg(not(feature = "serve"))]
    let serving = false;
    if !serving {
        signal::install();
    }
    let outcome = match cli.command {
        Command::Run {
            config,
            out,
            force,
            quiet,
        } => run_cmd::run(&config, &out, force, quiet),
        Command::Sweep {
            file,
            out,
            force,
            resume,
            keep_trajectories,
            limit,
            quiet,
        } => sweep_cmd::sweep(sweep_cmd::Options {
            file: &file,
            out: &out,
            force,
            resume,
            keep_trajectories,
            limit,
            quiet,
        }),
        Command::Reproduce {
            figures,
            out,
            force,
            quiet,
            set,
            params,
        } => reproduce_cmd::reproduce(reproduce_cmd::Options {
            figures: &figures,
            out: &out,
            force,
            quiet,
            set: &set,
            params_file: params.as_deref(),
        }),
        Command::Convergence {
            out,
            force,
            quiet,
            dt_max,
            dt_min,
            t_end,
        } => reproduce_cmd::convergence(&out, force, quiet, (dt_max, dt_min, t_end)),
        Command::Modes {
            nodes,
            topology,
            pinned,
            json,
        } => modes_cmd::modes(nodes, topology, pinned, json),
        #[cfg(feature = "serve")]
        Command::Serve(opts) => serve::serve(opts),
    };
    match outcome {
        Ok(code) => code,
        Err(report) => {
            let interrupted = report.downcast_ref::<signal::Interrupted>().is_some()
                || report
                    .chain()
                    .any(|e| e.downcast_ref::<signal::Interrupted>().is_some());
            if interrupted {
                // A plain line, not a diagnostic: stopping on request is not a failure of input.
                eprintln!("{report}");
                ExitCode::from(signal::EXIT_INTERRUPTED)
            } else {
                eprintln!("{report:?}");
                ExitCode::from(2)
            }
        }
    }
}
