//! What one request may ask of the server, each limit a flag of `larvamech serve`.
//!
//! The defaults let the page do everything the paper's figures need (11 to a few dozen nodes,
//! tens of time units at dt = 1e-3, sweeps of a few hundred runs) while keeping one request to
//! seconds of CPU and a few megabytes of JSON on a small machine.

use super::api::ApiError;
use crate::config::Resolved;
use axum::http::StatusCode;
use larvamech::Scheme;

/// The server's limits.
#[derive(Debug, Clone, clap::Args)]
pub struct Limits {
    /// Largest node count (`body.nodes`) a request may ask for.
    #[arg(long, default_value_t = 256)]
    pub max_nodes: usize,
    /// Most time steps in one run (`run.t_end / run.dt`; with `scheme = "exact"`, also the
    /// largest `run.max_events`).
    #[arg(long, default_value_t = 2_000_000)]
    pub max_steps: u64,
    /// Most samples `POST /api/run` returns (`run.t_end / (run.dt × run.record_every)`).
    #[arg(long, default_value_t = 10_000)]
    pub max_samples: u64,
    /// Most runs in one sweep.
    #[arg(long, default_value_t = 2_000)]
    pub max_sweep_runs: usize,
    /// Most node-steps in one sweep (the sum over its runs of nodes × steps).
    #[arg(long, default_value_t = 2e10)]
    pub max_sweep_work: f64,
    /// Jobs (runs and sweeps) computing at once.
    #[arg(long, default_value_t = 2)]
    pub max_jobs: usize,
    /// Jobs waiting for a slot; a request beyond them is refused with 503.
    #[arg(long, default_value_t = 16)]
    pub max_queue: usize,
    /// Largest request body, in bytes (413 beyond).
    #[arg(long, default_value_t = 1 << 20)]
    pub max_body: usize,
}

impl Limits {
    /// Refuses limits that would make the server useless.
    pub fn check(&self) -> miette::Result<()> {
        if self.max_jobs == 0 {
            return Err(miette::miette!(
                "--max-jobs 0 is not allowed: at least one job must be able to run"
            ));
        }
        if self.max_sweep_work.is_nan() || self.max_sweep_work <= 0.0 {
            return Err(miette::miette!(
                "--max-sweep-work {} is not allowed: must be > 0",
                self.max_sweep_work
            ));
        }
        Ok(())
    }

    /// Checks one run's size: nodes, steps and (when `samples`) the samples it would return.
    pub fn check_run(&self, r: &Resolved, samples: bool) -> Result<(), ApiError> {
        let over = |field: &str, message: String| {
            Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                message,
                Some(field.to_string()),
            ))
        };
        let nodes = r.model.nodes();
        if nodes > self.max_nodes {
            return over(
                "body.nodes",
                format!(
                    "body.nodes = {nodes} is over this server's limit of {} nodes (larvamech serve --max-nodes)",
                    self.max_nodes
                ),
            );
        }
        let s = &r.settings;
        let steps = s.steps();
        if steps > self.max_steps {
            return over(
                "run.t_end",
                format!(
                    "run.t_end / run.dt = {steps} steps is over this server's limit of {} steps (larvamech serve --max-steps): shorten run.t_end or raise run.dt",
                    self.max_steps
                ),
            );
        }
        if s.scheme == Scheme::Exact && s.max_events > self.max_steps {
            return over(
                "run.max_events",
                format!(
                    "run.max_events = {} is over this server's limit of {} events (larvamech serve --max-steps): lower run.max_events",
                    s.max_events, self.max_steps
                ),
            );
        }
        if samples {
            let n = steps / s.record_every + 2;
            if n > self.max_samples {
                return over(
                    "run.record_every",
                    format!(
                        "run.record_every = {} would return {n} samples, over this server's limit of {} (larvamech serve --max-samples): raise run.record_every to at least {}",
                        s.record_every,
                        self.max_samples,
                        steps.div_ceil(self.max_samples.saturating_sub(2).max(1))
                    ),
                );
            }
        }
        Ok(())
    }

    /// Checks a sweep's total work (its runs each passed [`Limits::check_run`]).
    pub fn check_sweep_work(&self, runs: &[Resolved]) -> Result<(), ApiError> {
        let work: f64 = runs
            .iter()
            .map(|r| r.model.nodes() as f64 * r.settings.steps() as f64)
            .sum();
        if work > self.max_sweep_work {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                format!(
                    "the sweep needs {work:.3e} node-steps, over this server's limit of {:.3e} (larvamech serve --max-sweep-work): fewer runs, or shorter ones",
                    self.max_sweep_work
                ),
                Some("sweep".into()),
            ));
        }
        Ok(())
    }
}
