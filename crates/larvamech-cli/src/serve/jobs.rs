//! The server's work: one run with its samples and energy ledger over time, and sweep jobs
//! that stream their rows. All of it runs on blocking threads (and rayon), never on the async
//! executor, under `max_jobs` slots with at most `max_queue` jobs waiting.

use super::api::ApiError;
use super::limits::Limits;
use crate::config::Resolved;
use crate::sweep_cmd::{self, Plan};
use axum::http::StatusCode;
use larvamech::{Cancel, Observer, Simulation, Termination, Trajectory};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};

/// Finished sweeps kept for their `runs.csv` (the oldest finished one goes first).
const KEPT_JOBS: usize = 32;

/// Shared state of the server.
#[derive(Clone)]
pub struct Jobs {
    inner: Arc<Inner>,
}

struct Inner {
    limits: Limits,
    slots: Arc<Semaphore>,
    /// Jobs running or waiting for a slot.
    admitted: AtomicUsize,
    sweeps: Mutex<VecDeque<Arc<Sweep>>>,
    next_id: AtomicU64,
}

/// A job's place: while held it counts against `max_jobs + max_queue`.
pub struct Ticket {
    jobs: Jobs,
}

impl Drop for Ticket {
    fn drop(&mut self) {
        self.jobs.inner.admitted.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Set on drop unless disarmed: a request whose client went away cancels its run.
pub struct CancelOnDrop(pub Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

impl Jobs {
    /// No jobs yet.
    pub fn new(limits: Limits) -> Jobs {
        Jobs {
            inner: Arc::new(Inner {
                slots: Arc::new(Semaphore::new(limits.max_jobs)),
                limits,
                admitted: AtomicUsize::new(0),
                sweeps: Mutex::new(VecDeque::new()),
                next_id: AtomicU64::new(1),
            }),
        }
    }

    /// The limits.
    pub fn limits(&self) -> &Limits {
        &self.inner.limits
    }

    /// A place for one more job, or 503 when `max_jobs + max_queue` are taken.
    pub fn admit(&self) -> Result<Ticket, ApiError> {
        let cap = self.inner.limits.max_jobs + self.inner.limits.max_queue;
        let taken = self.inner.admitted.fetch_add(1, Ordering::SeqCst);
        let ticket = Ticket { jobs: self.clone() };
        if taken >= cap {
            return Err(ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                format!(
                    "the server is busy: {} jobs are running or waiting (larvamech serve --max-jobs, --max-queue); try again shortly",
                    taken
                ),
                None,
            ));
        }
        Ok(ticket)
    }

    /// Waits for a free slot.
    async fn slot(&self) -> OwnedSemaphorePermit {
        self.inner
            .slots
            .clone()
            .acquire_owned()
            .await
            .expect("the semaphore is never closed")
    }

    /// Runs `work` on a blocking thread once a slot is free.
    pub async fn blocking<T: Send + 'static>(
        &self,
        ticket: Ticket,
        work: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, ApiError> {
        let permit = self.slot().await;
        tokio::task::spawn_blocking(move || {
            let _held = (ticket, permit);
            work()
        })
        .await
        .map_err(|e| internal(format!("the job failed: {e}")))
    }

    /// Runs `r` on a blocking thread once a slot is free; `None` if cancelled.
    pub async fn run(
        &self,
        ticket: Ticket,
        r: Resolved,
        cancel: Arc<AtomicBool>,
    ) -> Result<Option<RunOutput>, ApiError> {
        self.blocking(ticket, move || simulate(&r, &cancel)).await?
    }

    /// Starts a sweep job: it waits for a slot, then runs chunk by chunk, publishing rows.
    pub fn start_sweep(&self, ticket: Ticket, plan: Plan, runs: Vec<Resolved>) -> Arc<Sweep> {
        let id = self.inner.next_id.fetch_add(1, Ordering::SeqCst);
        let (tx, _) = watch::channel(0u64);
        let job = Arc::new(Sweep {
            id,
            header: sweep_cmd::header(&plan),
            total: runs.len(),
            cancel: Cancel::new(),
            listeners: AtomicUsize::new(0),
            state: Mutex::new(SweepState::default()),
            changed: tx,
        });
        {
            let mut sweeps = self.inner.sweeps.lock().expect("not poisoned");
            // Forget the oldest finished sweeps beyond KEPT_JOBS.
            while sweeps.len() >= KEPT_JOBS {
                match sweeps.iter().position(|s| s.is_done()) {
                    Some(i) => {
                        sweeps.remove(i);
                    }
                    None => break,
                }
            }
            sweeps.push_back(job.clone());
        }
        let jobs = self.clone();
        let running = job.clone();
        tokio::spawn(async move {
            let permit = jobs.slot().await;
            let outcome = tokio::task::spawn_blocking(move || {
                let _held = (ticket, permit);
                running.execute(&plan, &runs);
            })
            .await;
            if let Err(e) = outcome {
                job.finish(Done::Failed(format!("the sweep failed: {e}")));
            }
        });
        self.sweep(id).expect("just added")
    }

    /// The sweep `id`, if known.
    pub fn sweep(&self, id: u64) -> Option<Arc<Sweep>> {
        let sweeps = self.inner.sweeps.lock().expect("not poisoned");
        sweeps.iter().find(|s| s.id == id).cloned()
    }

    /// Cancels every sweep (at shutdown).
    pub fn cancel_all(&self) {
        for s in self.inner.sweeps.lock().expect("not poisoned").iter() {
            s.cancel();
        }
    }
}

fn internal(message: String) -> ApiError {
    ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, message, None)
}

/// A run's answer: its `summary.json`, its samples, and the ledger at every sample.
#[derive(Debug, Serialize)]
pub struct RunOutput {
    /// Exactly what `larvamech run` writes as `summary.json`.
    pub summary: serde_json::Value,
    /// Each segment as `[tail, head]` node indices.
    pub segments: Vec<[usize; 2]>,
    /// Whether the body has friction (only then can a node be stuck).
    pub friction: bool,
    /// The recorded samples.
    pub samples: Samples,
    /// The energy ledger at every sample (docs/model.md §3).
    pub energy: EnergySeries,
}

/// Samples as rows: `x[k][i]` is node `i` at `t[k]`.
#[derive(Debug, Serialize, Default)]
pub struct Samples {
    /// Times.
    pub t: Vec<f64>,
    /// Displacements.
    pub x: Vec<Vec<f64>>,
    /// Velocities.
    pub v: Vec<Vec<f64>>,
    /// Clamped muscle tensions per segment.
    pub u: Vec<Vec<f64>>,
    /// Segment strains (the library's `Model::strains`).
    pub strain: Vec<Vec<f64>>,
}

/// The ledger's terms at every sample.
#[derive(Debug, Serialize, Default)]
pub struct EnergySeries {
    /// Kinetic energy.
    pub kinetic: Vec<f64>,
    /// Elastic energy.
    pub elastic: Vec<f64>,
    /// Dissipated by viscosity so far.
    pub viscous: Vec<f64>,
    /// Dissipated by friction so far.
    pub friction: Vec<f64>,
    /// Work done by the muscles so far.
    pub muscle_work: Vec<f64>,
    /// Work done by the drives so far.
    pub drive_work: Vec<f64>,
    /// Relative balance error.
    pub balance_error: Vec<f64>,
}

/// Runs `r` as `larvamech run` does (the same stepping as `Simulation::run`: a sample at
/// `t = 0`, every `record_every` steps and at the end), also reading the ledger at each sample;
/// checks `cancel` between samples.
fn simulate(r: &Resolved, cancel: &AtomicBool) -> Result<Option<RunOutput>, ApiError> {
    let mut sim = Simulation::new(
        &r.model,
        r.controller.as_ref(),
        r.initial.clone(),
        r.settings,
    )
    .map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            e.to_string(),
            Some(e.field.to_string()),
        )
    })?;
    let mut trajectory = Trajectory::new(&r.model);
    let mut energy = EnergySeries::default();
    let mut sample = |sim: &mut Simulation<'_>, energy: &mut EnergySeries| {
        let u = sim.tensions().to_vec();
        let s = sim.state();
        trajectory.record(s.t, &s.x, &s.v, &u);
        let e = sim.tally().ledger.report(&r.model, s);
        energy.kinetic.push(e.kinetic);
        energy.elastic.push(e.elastic);
        energy.viscous.push(e.viscous);
        energy.friction.push(e.friction);
        energy.muscle_work.push(e.muscle_work);
        energy.drive_work.push(e.drive_work);
        energy.balance_error.push(e.balance_error);
    };
    sample(&mut sim, &mut energy);
    let total = r.settings.steps();
    let stride = r.settings.record_every;
    let mut n = 0;
    while !sim.is_finished() {
        if cancel.load(Ordering::SeqCst) {
            return Ok(None);
        }
        n = (n + stride).min(total);
        let diverged = matches!(
            sim.advance_to(n as f64 * r.settings.dt),
            Some(Termination::Diverged(_))
        );
        if !diverged {
            sample(&mut sim, &mut energy);
        }
    }
    let result = sim.finish();
    let tr = &trajectory;
    let samples = Samples {
        t: tr.t.clone(),
        x: (0..tr.len()).map(|k| tr.x_at(k).to_vec()).collect(),
        v: (0..tr.len()).map(|k| tr.v_at(k).to_vec()).collect(),
        u: (0..tr.len()).map(|k| tr.u_at(k).to_vec()).collect(),
        strain: (0..tr.len()).map(|k| r.model.strains(tr.x_at(k))).collect(),
    };
    Ok(Some(RunOutput {
        summary: crate::run_cmd::summary(&r.config, &result, tr.len()),
        segments: r
            .model
            .segments()
            .iter()
            .map(|s| [s.tail, s.head])
            .collect(),
        friction: r.model.friction_params().gamma > 0.0,
        samples,
        energy,
    }))
}

/// Runs `r` to the end and writes its files (`larvamech run`'s writers) into a temporary
/// directory; returns the bytes of `name`.
pub fn run_file(r: &Resolved, name: &str) -> Result<Vec<u8>, ApiError> {
    let mut trajectory = Trajectory::new(&r.model);
    let result = Simulation::new(
        &r.model,
        r.controller.as_ref(),
        r.initial.clone(),
        r.settings,
    )
    .map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            e.to_string(),
            Some(e.field.to_string()),
        )
    })?
    .run(&mut trajectory);
    in_temp_dir(name, |dir| {
        crate::run_cmd::write_outputs(dir, &r.config, &result, &trajectory)
    })
}

/// Writes files into a fresh temporary directory with `write` and reads back `name`.
pub fn in_temp_dir(
    name: &str,
    write: impl FnOnce(&crate::output::OutDir) -> miette::Result<()>,
) -> Result<Vec<u8>, ApiError> {
    let tmp = tempfile::tempdir().map_err(|e| internal(format!("no temporary directory: {e}")))?;
    let dir =
        crate::output::OutDir::prepare(tmp.path(), true).map_err(|e| internal(e.to_string()))?;
    write(&dir).map_err(|e| internal(e.to_string()))?;
    std::fs::read(tmp.path().join(name)).map_err(|e| internal(format!("cannot read {name}: {e}")))
}

/// How a sweep ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Done {
    /// Every run finished.
    Completed,
    /// Cancelled (DELETE, its last listener gone, or shutdown).
    Cancelled,
    /// A run could not be done.
    Failed(String),
}

/// What a sweep has done so far.
#[derive(Debug, Default)]
pub struct SweepState {
    /// Finished rows, in run order, as `runs.csv` writes them.
    pub rows: Vec<Vec<String>>,
    /// Set once it has ended.
    pub done: Option<Done>,
}

/// A sweep job.
pub struct Sweep {
    /// Its id.
    pub id: u64,
    /// The columns of `runs.csv`.
    pub header: Vec<String>,
    /// Runs in all.
    pub total: usize,
    /// Set when the job ends early; the runs of the chunk in flight poll it, so a cancelled
    /// sweep frees its slot within milliseconds rather than after its chunk.
    cancel: Cancel,
    /// Open event streams.
    pub listeners: AtomicUsize,
    state: Mutex<SweepState>,
    changed: watch::Sender<u64>,
}

impl Sweep {
    /// Ends the job now: the runs of the chunk in flight stop and are discarded, no further
    /// chunk starts.
    pub fn cancel(&self) {
        self.cancel.cancel();
        self.finish(Done::Cancelled);
    }

    /// Whether it has ended.
    pub fn is_done(&self) -> bool {
        self.lock().done.is_some()
    }

    /// The state (rows and end), locked.
    pub fn lock(&self) -> std::sync::MutexGuard<'_, SweepState> {
        self.state.lock().expect("not poisoned")
    }

    /// A receiver told of every change.
    pub fn subscribe(&self) -> watch::Receiver<u64> {
        self.changed.subscribe()
    }

    fn finish(&self, done: Done) {
        let mut st = self.lock();
        if st.done.is_none() {
            st.done = Some(done);
        }
        drop(st);
        self.changed.send_modify(|v| *v += 1);
    }

    /// Runs the sweep chunk by chunk (the CLI's chunks, groups and batched engine), publishing
    /// each chunk's rows. A cancel stops the chunk's runs where they are (they poll the token).
    fn execute(&self, plan: &Plan, runs: &[Resolved]) {
        let chunk = sweep_cmd::chunk_len();
        let mut next = 0;
        while next < runs.len() {
            if self.cancel.is_cancelled() || self.is_done() {
                self.finish(Done::Cancelled);
                return;
            }
            let upto = (next + chunk).min(runs.len());
            let rows: miette::Result<Vec<Vec<Vec<String>>>> = sweep_cmd::groups(next, upto, false)
                .into_par_iter()
                .map(|g| sweep_cmd::group_rows(runs, plan, g, Some(&self.cancel)))
                .collect();
            match rows {
                Ok(rows) => {
                    let mut st = self.lock();
                    // Cancelled while the chunk ran: its rows may stop short, and are dropped.
                    if st.done.is_some() || self.cancel.is_cancelled() {
                        return;
                    }
                    st.rows.extend(rows.into_iter().flatten());
                    drop(st);
                    self.changed.send_modify(|v| *v += 1);
                }
                Err(e) => {
                    self.finish(Done::Failed(e.to_string()));
                    return;
                }
            }
            next = upto;
        }
        self.finish(Done::Completed);
    }
}
