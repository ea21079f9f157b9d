//! Running the bodies the figures build, with cancellation: every run is advanced in slices and
//! the request to stop is checked between them.

use crate::{Error, ReproduceParams};
use larvamech::batch::run_batch;
use larvamech::{
    Controller, Model, ModelParams, NoRecord, Observer, RunResult, RunSettings, Simulation, State,
    Termination, Trajectory,
};
use rayon::prelude::*;
use std::any::Any;
use std::collections::HashMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// What every figure function is given: the parameters, the flag that asks it to stop, and the
/// results already computed in this reproduction.
#[derive(Clone, Copy)]
pub(crate) struct Ctx<'a> {
    /// The parameters of the reproduction (validated).
    pub p: &'a ReproduceParams,
    cancel: &'a AtomicBool,
    memo: &'a Memo,
}

/// Results shared between the figures of one reproduction (Figs. 5B and 5C, 6, 7A and 7C) and
/// between the readings of one claim. Every value is a pure function of its key, so what is
/// remembered changes no output, only how often it is computed. It lives as long as the
/// [`Reproduction`](crate::Reproduction) that owns it, so nothing outlives the command that
/// asked for it (a server holding the library frees each reproduction's results with it).
#[derive(Default)]
pub(crate) struct Memo(Mutex<HashMap<String, Box<dyn Any + Send>>>);

impl<'a> Ctx<'a> {
    pub(crate) fn new(p: &'a ReproduceParams, cancel: &'a AtomicBool, memo: &'a Memo) -> Self {
        Ctx { p, cancel, memo }
    }

    /// The remembered value of `key`, if any.
    pub(crate) fn recall<T: Clone + 'static>(&self, key: &str) -> Option<T> {
        let table = self.memo.0.lock().unwrap_or_else(|e| e.into_inner());
        table.get(key).and_then(|v| v.downcast_ref::<T>()).cloned()
    }

    /// Remembers `value` under `key` for the rest of this reproduction.
    pub(crate) fn remember<T: Send + 'static>(&self, key: String, value: T) {
        let mut table = self.memo.0.lock().unwrap_or_else(|e| e.into_inner());
        table.insert(key, Box::new(value));
    }

    /// The same cancellation flag with other parameters (a reading of the claims).
    pub(crate) fn with_params<'b>(&self, p: &'b ReproduceParams) -> Ctx<'b>
    where
        'a: 'b,
    {
        Ctx {
            p,
            cancel: self.cancel,
            memo: self.memo,
        }
    }

    /// `Err(Cancelled)` once the caller has asked to stop.
    pub(crate) fn check(&self) -> Result<(), Error> {
        if self.cancel.load(Ordering::Relaxed) {
            Err(Error::Cancelled)
        } else {
            Ok(())
        }
    }
}

/// Fixed steps between two looks at the cancellation flag: a few milliseconds of one body.
const SLICE_STEPS: u64 = 1 << 16;

/// A batch is run whole (it cannot be interrupted), so runs longer than this many steps take the
/// one-body path, which is sliced; it gives the same bits (the batched engine's contract).
const BATCH_MAX_STEPS: u64 = 10_000_000;

/// Runs `model` as [`larvamech::run`] does — a sample at the start, every `record_every` steps
/// and at the end — but checks for cancellation every [`SLICE_STEPS`] fixed steps (the exact
/// scheme at every sample). Advancing a fixed-step run in slices gives the same bits as
/// advancing it at once: the step count, not the target time, drives it.
pub(crate) fn run_one(
    ctx: &Ctx<'_>,
    model: &Model,
    controller: &dyn Controller,
    initial: State,
    s: RunSettings,
    observer: &mut dyn Observer,
) -> Result<RunResult, Error> {
    let mut sim = Simulation::new(model, controller, initial, s)?;
    let mut u = Vec::new();
    sample(&mut sim, &mut u, observer);
    let total = s.steps();
    let slice = if s.scheme.is_fixed_step() {
        SLICE_STEPS
    } else {
        u64::MAX
    };
    let mut n: u64 = 0;
    while !sim.is_finished() {
        ctx.check()?;
        let next = n.saturating_add(s.record_every).min(total);
        while next - n > slice && !sim.is_finished() {
            n += slice;
            sim.advance_to(n as f64 * s.dt);
            ctx.check()?;
        }
        n = next;
        let diverged = matches!(
            sim.advance_to(n as f64 * s.dt),
            Some(Termination::Diverged(_))
        );
        if !diverged {
            sample(&mut sim, &mut u, observer);
        }
    }
    Ok(sim.finish())
}

fn sample(sim: &mut Simulation<'_>, u: &mut Vec<f64>, observer: &mut dyn Observer) {
    u.clear();
    u.extend_from_slice(sim.tensions());
    let s = sim.state();
    observer.record(s.t, &s.x, &s.v, u);
}

/// Runs many bodies of one layout: on the batched engine for the fixed-step schemes (unless the
/// runs are too long to be left uninterrupted), else one by one in parallel (the exact scheme's
/// events are each body's own).
pub(crate) fn run_many(
    ctx: &Ctx<'_>,
    models: &[&Model],
    controllers: &[&dyn Controller],
    states: &[State],
    s: RunSettings,
) -> Result<Vec<RunResult>, Error> {
    s.validate()?;
    ctx.check()?;
    if s.scheme.is_fixed_step() && s.steps() <= BATCH_MAX_STEPS {
        // The figures build every batch from one layout and passive or feedback controllers.
        return Ok(run_batch(models, controllers, states, s).expect("one body layout"));
    }
    models
        .par_iter()
        .zip(controllers)
        .zip(states)
        .map(|((m, c), st)| run_one(ctx, m, *c, st.clone(), s, &mut NoRecord))
        .collect()
}

/// Builds and runs one body (recording its trajectory if asked).
pub(crate) fn simulate(
    ctx: &Ctx<'_>,
    params: ModelParams,
    controller: &dyn Controller,
    x: Vec<f64>,
    v: Vec<f64>,
    s: RunSettings,
    record: bool,
) -> Result<(RunResult, Trajectory), Error> {
    let model = Model::new(params)?;
    let initial = State::new(&model, x, v)?;
    let mut traj = Trajectory::new(&model);
    let result = if record {
        run_one(ctx, &model, controller, initial, s, &mut traj)
    } else {
        run_one(ctx, &model, controller, initial, s, &mut NoRecord)
    }?;
    Ok((result, traj))
}
