//! Many bodies at once: the fixed-step schemes in structure-of-arrays form.
//!
//! Bodies of one node count, topology, pinned set and drive layout are packed [`LANES`] to a
//! chunk, lane `l` of every array belonging to body `l`: `x[i][l]` is node `i` of body `l`. The
//! step is the crate's one fixed-step kernel (`src/kernel.rs`, the same code
//! [`FixedStep`](crate::FixedStep) runs on one body) instantiated on eight-lane arrays
//! (`src/lanes.rs`), with the friction table and the stick rule as masks and selects (no
//! branches on the data). Steps are taken in blocks inside one call compiled under `pulp`'s
//! run-time dispatch, so the whole loop becomes AVX-512 instructions on a CPU that has them
//! (AVX2 or SSE2 otherwise); a block ends only when some lane needs attention (its body came to
//! rest, reached the end, or may have diverged). Because every lane does the one-body path's
//! operations in its order (no fused multiply–add), every result is bit for bit the one
//! [`run`](crate::run) gives.
//!
//! A lane whose body is done takes the next body at once, so bodies that come to rest early stop
//! costing time. Chunks are independent: callers spread them over threads.

use crate::cancel::{Cancel, poll_interval};
use crate::control::{ControlLaw, Controller};
use crate::error::ParamError;
use crate::integrators::Scheme;
use crate::integrators::kernel::{self, Accumulators, Coefficients, Rows, Shape, muscles};
use crate::laws::Band;
use crate::laws::drive::{self, ANCHOR_EVERY, Phasor, Turn, Wave};
use crate::ledger::{Ledger, Tally};
use crate::model::{Model, State, first_non_finite};
use crate::run::{NoRecord, RunResult, RunSettings, Simulation, Termination, check_state};
use crate::simd::{Eight, F8};

/// Bodies per chunk: eight `f64` lanes fill one AVX-512 register.
pub const LANES: usize = 8;

/// Why a set of bodies cannot be run as one batch.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BatchError {
    /// The bodies differ in node count, topology, pinned nodes or drive layout.
    #[error("body {index} cannot share a batch with body 0: {what} differs")]
    Incompatible {
        /// The first body that differs.
        index: usize,
        /// What differs.
        what: &'static str,
    },
    /// The run settings are not valid (as [`RunSettings::validate`] says).
    #[error("{0}")]
    Settings(#[from] ParamError),
    /// An initial state does not fit its model.
    #[error("initial state of body {index}: {source}")]
    InitialState {
        /// The body.
        index: usize,
        /// What is wrong with it.
        source: ParamError,
    },
    /// The exact scheme is event-driven: each body has its own events, so it runs on the
    /// one-body path ([`run`](crate::run)).
    #[error("the batched engine runs the fixed-step schemes (euler, symplectic), not {0}")]
    UnsupportedScheme(crate::Scheme),
    /// Inputs of different lengths.
    #[error(
        "{models} models, {controllers} controllers and {states} initial states: one of each per body"
    )]
    Lengths {
        /// Models given.
        models: usize,
        /// Controllers given.
        controllers: usize,
        /// States given.
        states: usize,
    },
}

/// Whether `controller` can run in a lane, and its gain (0 for passive). Other controllers (a
/// prescribed command, a controller with memory) run on the one-body path.
fn feedback_gain(controller: &dyn Controller) -> Option<(bool, f64)> {
    match controller.law() {
        ControlLaw::Passive => Some((false, 0.0)),
        ControlLaw::StrainRateFeedback { beta } => Some((true, beta)),
        ControlLaw::General => None,
    }
}

/// Checks that `models` can share batches: one node count, topology, pinned set and drive
/// layout.
pub fn check_batchable(models: &[&Model]) -> Result<(), BatchError> {
    let Some(first) = models.first() else {
        return Ok(());
    };
    for (index, m) in models.iter().enumerate() {
        let differs = |what| Err(BatchError::Incompatible { index, what });
        if m.nodes() != first.nodes() {
            return differs("the node count");
        }
        if m.topology() != first.topology() {
            return differs("the topology");
        }
        if m.pinned_mask() != first.pinned_mask() {
            return differs("the set of pinned nodes");
        }
        if m.drives().len() != first.drives().len()
            || m.drives()
                .iter()
                .zip(first.drives())
                .any(|(a, b)| a.nodes != b.nodes)
        {
            return differs("the drives' nodes");
        }
    }
    Ok(())
}

/// Runs every body with `settings` (shared: scheme, step, duration, stopping), as
/// [`run`](crate::run) with [`NoRecord`](crate::NoRecord) would, and returns the results in order.
///
/// The settings are validated as [`run`](crate::run) validates them, and every initial state
/// must have one position and one velocity per node. Bodies under passive or strain-rate
/// feedback control share vector lanes; any other controller (prescribed, or with memory) runs
/// its body on the one-body path, with the same results.
pub fn run_batch(
    models: &[&Model],
    controllers: &[&dyn Controller],
    initial: &[State],
    settings: RunSettings,
) -> Result<Vec<RunResult>, BatchError> {
    run_batch_inner(models, controllers, initial, settings, None)
}

/// [`run_batch`], stopping once `cancel` is set (from another thread): bodies that finished
/// before are reported as they ended, every other one with
/// [`Termination::Cancelled`] and the state it reached (its initial state if it never started).
pub fn run_batch_cancellable(
    models: &[&Model],
    controllers: &[&dyn Controller],
    initial: &[State],
    settings: RunSettings,
    cancel: &Cancel,
) -> Result<Vec<RunResult>, BatchError> {
    run_batch_inner(models, controllers, initial, settings, Some(cancel))
}

fn run_batch_inner(
    models: &[&Model],
    controllers: &[&dyn Controller],
    initial: &[State],
    settings: RunSettings,
    cancel: Option<&Cancel>,
) -> Result<Vec<RunResult>, BatchError> {
    if models.len() != controllers.len() || models.len() != initial.len() {
        return Err(BatchError::Lengths {
            models: models.len(),
            controllers: controllers.len(),
            states: initial.len(),
        });
    }
    settings.validate()?;
    if !settings.scheme.is_fixed_step() {
        return Err(BatchError::UnsupportedScheme(settings.scheme));
    }
    for (index, (model, state)) in models.iter().zip(initial).enumerate() {
        check_state(model, state).map_err(|source| BatchError::InitialState { index, source })?;
    }
    check_batchable(models)?;
    // Bodies whose controller has no lane form run one by one; the rest share chunks.
    let (laned, alone): (Vec<usize>, Vec<usize>) = (0..models.len()).partition(|&k| {
        feedback_gain(controllers[k]).is_some() && controllers[k].memory_len(models[k]) == 0
    });
    let mut results: Vec<Option<RunResult>> = vec![None; models.len()];
    if let Some(&first) = laned.first() {
        let pick = |k: &usize| (models[*k], controllers[*k], initial[*k].clone());
        let (m, c, s): (Vec<&Model>, Vec<&dyn Controller>, Vec<State>) = {
            let mut m = Vec::with_capacity(laned.len());
            let mut c = Vec::with_capacity(laned.len());
            let mut s = Vec::with_capacity(laned.len());
            for k in &laned {
                let (a, b, d) = pick(k);
                m.push(a);
                c.push(b);
                s.push(d);
            }
            (m, c, s)
        };
        let first = models[first];
        // AVX-512 registers with mask registers where the CPU has them (`simd/zmm.rs`); pairs
        // of AVX2 registers whose masks stay compare results where it has AVX2 only
        // (`simd/ymm.rs`: the portable arrays compiled for AVX2 spend much of a step
        // converting masks); portable eight-lane arrays under run-time dispatch otherwise.
        // All give the same bits.
        #[cfg(target_arch = "x86_64")]
        let done = match (
            crate::simd::zmm::Z8::available(),
            crate::simd::ymm::Y8::available(),
        ) {
            (Some(ctx), _) => {
                run_chunk::<crate::simd::zmm::Z8>(ctx, first, &m, &c, &s, settings, cancel)
            }
            (None, Some(ctx)) => {
                run_chunk::<crate::simd::ymm::Y8>(ctx, first, &m, &c, &s, settings, cancel)
            }
            (None, None) => run_chunk::<F8>((), first, &m, &c, &s, settings, cancel),
        };
        #[cfg(not(target_arch = "x86_64"))]
        let done = run_chunk::<F8>((), first, &m, &c, &s, settings, cancel);
        for (k, r) in laned.into_iter().zip(done) {
            results[k] = Some(r);
        }
    }
    for &k in &alone {
        let sim = Simulation::new(models[k], controllers[k], initial[k].clone(), settings)?;
        let sim = match cancel {
            Some(c) => sim.with_cancel(c.clone()),
            None => sim,
        };
        results[k] = Some(sim.run(&mut NoRecord));
    }
    Ok(results
        .into_iter()
        .map(|r| r.expect("every body ran"))
        .collect())
}

/// [`run_batch`] on lane type `L`: one chunk, refilled — a lane whose body is done takes the
/// next body at once, so bodies that come to rest (or diverge) early stop costing time.
fn run_chunk<L: Eight>(
    ctx: L::Ctx,
    first: &Model,
    models: &[&Model],
    controllers: &[&dyn Controller],
    initial: &[State],
    settings: RunSettings,
    cancel: Option<&Cancel>,
) -> Vec<RunResult> {
    let mut chunk = Chunk::<L>::empty(ctx, first, settings);
    let mut results: Vec<Option<RunResult>> = vec![None; models.len()];
    let mut next = 0;
    loop {
        if cancel.is_some_and(Cancel::is_cancelled) {
            // Every body still in a lane ends where it is; those never loaded where they began.
            for (body, result) in chunk.settle(Stop::cancelled(ctx)) {
                results[body] = Some(result);
            }
            for k in next..models.len() {
                results[k] = Some(RunResult::unstarted(
                    models[k],
                    &initial[k],
                    Termination::Cancelled,
                ));
            }
            break;
        }
        for l in 0..LANES {
            if chunk.body[l].is_none() && next < models.len() {
                chunk.load(l, next, models[next], controllers[next], &initial[next]);
                next += 1;
            }
        }
        if chunk.body.iter().all(Option::is_none) {
            break;
        }
        let euler = settings.scheme == Scheme::Euler;
        let c = &mut chunk;
        // `#[inline(always)]` on each closure: it must be compiled inside the vectorised
        // function (with its instruction set), not beside it.
        let stop = match (euler, c.feedback) {
            (true, false) => L::vectorize(
                ctx,
                #[inline(always)]
                || c.block::<true, { muscles::NONE }>(cancel),
            ),
            (false, false) => L::vectorize(
                ctx,
                #[inline(always)]
                || c.block::<false, { muscles::NONE }>(cancel),
            ),
            (true, true) => L::vectorize(
                ctx,
                #[inline(always)]
                || c.block::<true, { muscles::FEEDBACK }>(cancel),
            ),
            (false, true) => L::vectorize(
                ctx,
                #[inline(always)]
                || c.block::<false, { muscles::FEEDBACK }>(cancel),
            ),
        };
        for (body, result) in chunk.settle(stop) {
            results[body] = Some(result);
        }
    }
    results
        .into_iter()
        .map(|r| r.expect("every body ran"))
        .collect()
}

/// Why a block of steps ended: the lanes that need attention before the next step is kept.
#[derive(Clone, Copy)]
struct Stop<L: Eight> {
    /// At rest, with stopping at rest asked for.
    resting: L::Mask,
    /// At the end of the run.
    at_end: L::Mask,
    /// The new state may not be finite.
    suspect: L::Mask,
    /// The cancel token was set: every lane not otherwise stopped ends where it is.
    cancelled: bool,
}

impl<L: Eight> Stop<L> {
    /// A stop for the cancel token alone.
    fn cancelled(ctx: L::Ctx) -> Self {
        let no = L::flag(ctx, false);
        Stop {
            resting: no,
            at_end: no,
            suspect: no,
            cancelled: true,
        }
    }
}

/// One chunk of up to [`LANES`] bodies, on lane type `L`.
struct Chunk<'a, L: Eight> {
    /// The body in each lane, by its index in the input, and its model.
    body: [Option<usize>; LANES],
    models: [Option<&'a Model>; LANES],
    settings: RunSettings,
    ctx: L::Ctx,
    shape: Shape,
    /// Each lane's coefficients, as `Coefficients::of` gives them for its body.
    k: Coefficients<L>,
    /// Whether any lane has had strain-rate feedback (the others have `u = 0`).
    feedback: bool,
    /// Each drive of each lane (`laws::drive`), its turn per step, and its phasor at the
    /// lane's step count (set when a block starts, turned and re-anchored as it runs).
    waves: Vec<[Wave; LANES]>,
    turns: Vec<Turn<L>>,
    phasors: Vec<Phasor<L>>,
    /// The state and running counts now, and after the step being taken.
    now: Rows<L>,
    next: Rows<L>,
    /// Drive force on each node.
    drive: Vec<L>,
    // Per-lane bookkeeping.
    /// Lanes holding a body that is still running.
    live: L::Mask,
    /// Each lane's ledger as opened (its `initial`).
    opened: [Ledger; LANES],
    /// Since when each lane has been at rest; NaN if it is not.
    rest_since: L,
    /// Steps taken, and the start time: a lane's time is `origin + steps·dt`, as on the
    /// one-body path.
    steps: L,
    origin: L,
    done: [Option<Termination>; LANES],
    initial_com: [f64; LANES],
}

/// Lane `l` of `x`.
#[inline(always)]
fn get<L: Eight>(x: L, l: usize) -> f64 {
    x.to_array()[l]
}

/// `x` with lane `l` set to `value`.
#[inline(always)]
fn put<L: Eight>(x: &mut L, ctx: L::Ctx, l: usize, value: f64) {
    let mut lanes = x.to_array();
    lanes[l] = value;
    *x = L::from_array(ctx, lanes);
}

/// Lane `l` of every row in `rows` set from `values`.
fn set_lane<L: Eight>(
    rows: &mut [L],
    ctx: L::Ctx,
    l: usize,
    values: impl IntoIterator<Item = f64>,
) {
    for (row, value) in rows.iter_mut().zip(values) {
        put(row, ctx, l, value);
    }
}

/// Lane `l` of every row.
fn lane<L: Eight>(rows: &[L], l: usize) -> Vec<f64> {
    rows.iter().map(|&r| get(r, l)).collect()
}

/// Every row of `rows`: `take` where `m` is set, else as it is.
fn merge<L: Eight>(rows: &mut [L], take: &[L], m: L::Mask) {
    for (row, &t) in rows.iter_mut().zip(take) {
        *row = L::select(m, t, *row);
    }
}

impl<'a, L: Eight> Chunk<'a, L> {
    /// A chunk for bodies shaped like `first`, every lane empty.
    fn empty(ctx: L::Ctx, first: &'a Model, settings: RunSettings) -> Self {
        let shape = Shape::of(first);
        let drives = first.drives().len();
        let zero = L::splat(ctx, 0.0);
        let no = L::flag(ctx, false);
        Chunk {
            body: [None; LANES],
            models: [None; LANES],
            settings,
            ctx,
            k: Coefficients {
                ctx,
                h: L::splat(ctx, settings.dt),
                two_zeta: zero,
                neg_beta: zero,
                limit: zero,
                feedback: no,
                band: Band {
                    forward_static: zero,
                    neg_backward_static: zero,
                    neg_forward_kinetic: zero,
                    backward_kinetic: zero,
                },
                stick: no,
                any_stick: false,
            },
            feedback: false,
            waves: vec![[Wave::ZERO; LANES]; drives],
            turns: vec![
                Turn {
                    cos: zero,
                    sin: zero
                };
                drives
            ],
            phasors: vec![
                Phasor {
                    cos: zero,
                    sin: zero
                };
                drives
            ],
            now: Rows::zeros(&shape, ctx),
            next: Rows::zeros(&shape, ctx),
            drive: vec![zero; shape.n],
            shape,
            live: no,
            opened: [Ledger::default(); LANES],
            rest_since: L::splat(ctx, f64::NAN),
            steps: zero,
            origin: zero,
            done: std::array::from_fn(|_| Some(Termination::Completed)),
            initial_com: [0.0; LANES],
        }
    }

    /// Sets lane `l` of every per-lane coefficient from `c`.
    fn set_coefficients(&mut self, l: usize, c: &Coefficients<f64>) {
        let (ctx, k) = (self.ctx, &mut self.k);
        for (lanes, value) in [
            (&mut k.two_zeta, c.two_zeta),
            (&mut k.neg_beta, c.neg_beta),
            (&mut k.limit, c.limit),
            (&mut k.band.forward_static, c.band.forward_static),
            (&mut k.band.neg_backward_static, c.band.neg_backward_static),
            (&mut k.band.neg_forward_kinetic, c.band.neg_forward_kinetic),
            (&mut k.band.backward_kinetic, c.band.backward_kinetic),
        ] {
            put(lanes, ctx, l, value);
        }
        L::set(&mut k.feedback, l, c.feedback);
        L::set(&mut k.stick, l, c.stick);
        k.any_stick = L::any(k.stick);
    }

    /// Puts body `index` into lane `l`, as the one-body path would start it.
    fn load(
        &mut self,
        l: usize,
        index: usize,
        model: &'a Model,
        controller: &dyn Controller,
        initial: &State,
    ) {
        let ctx = self.ctx;
        let (feedback, beta) = feedback_gain(controller).expect("checked by check_batchable");
        let c = Coefficients::of(model, self.settings.dt, feedback.then_some(beta));
        self.set_coefficients(l, &c);
        self.feedback |= c.feedback;
        for (d, drive) in model.drives().iter().enumerate() {
            self.set_wave(l, d, Wave::from(drive));
        }
        let tally = Tally::open(model, initial);
        self.opened[l] = tally.ledger;
        // Both row sets: a lane is wholly this body's, whichever set the next step reads.
        // The lane was emptied (all zeros) when its last body left, or never held one.
        for rows in [&mut self.now, &mut self.next] {
            set_lane(&mut rows.x, ctx, l, initial.x.iter().copied());
            set_lane(&mut rows.v, ctx, l, initial.v.iter().copied());
            set_lane(
                &mut rows.movements,
                ctx,
                l,
                tally.movements.iter().map(|&m| m as f64),
            );
        }
        put(&mut self.rest_since, ctx, l, f64::NAN);
        put(&mut self.steps, ctx, l, 0.0);
        put(&mut self.origin, ctx, l, initial.t);
        L::set(&mut self.live, l, true);
        self.done[l] = None;
        self.initial_com[l] = initial.centre_of_mass();
        self.body[l] = Some(index);
        self.models[l] = Some(model);
    }

    /// Empties lane `l`: zero state and coefficients, so that it computes nothing that could
    /// slow the others (no NaN, no subnormal) until a body is loaded.
    fn unload(&mut self, l: usize) {
        let ctx = self.ctx;
        for rows in [&mut self.now, &mut self.next] {
            for row in rows.vectors_mut() {
                set_lane(row, ctx, l, std::iter::repeat(0.0));
            }
        }
        self.set_coefficients(l, &Coefficients::zero());
        for d in 0..self.waves.len() {
            self.set_wave(l, d, Wave::ZERO);
        }
        L::set(&mut self.live, l, false);
        self.models[l] = None;
    }

    /// Sets drive `d` of lane `l` to `w`, and its turn.
    fn set_wave(&mut self, l: usize, d: usize, w: Wave) {
        let turn = w.turn(self.settings.dt);
        self.waves[d][l] = w;
        put(&mut self.turns[d].cos, self.ctx, l, turn.cos);
        put(&mut self.turns[d].sin, self.ctx, l, turn.sin);
    }

    /// Every drive's phasor at each lane's step count (`Phasor::at`), and the steps left to
    /// each lane's next anchor.
    fn sync_phasors(&mut self) -> L {
        let (ctx, h) = (self.ctx, self.settings.dt);
        let (steps, origin) = (self.steps.to_array(), self.origin.to_array());
        for (d, waves) in self.waves.iter().enumerate() {
            let turns = (self.turns[d].cos.to_array(), self.turns[d].sin.to_array());
            let p: [Phasor<f64>; LANES] = std::array::from_fn(|l| {
                let turn = Turn {
                    cos: turns.0[l],
                    sin: turns.1[l],
                };
                Phasor::at(&waves[l], &turn, origin[l], h, steps[l] as u64)
            });
            self.phasors[d] = Phasor {
                cos: L::from_array(ctx, std::array::from_fn(|l| p[l].cos)),
                sin: L::from_array(ctx, std::array::from_fn(|l| p[l].sin)),
            };
        }
        L::from_array(
            ctx,
            std::array::from_fn(|l| (ANCHOR_EVERY - steps[l] as u64 % ANCHOR_EVERY) as f64),
        )
    }

    /// The drives' phasors anchored afresh on the lanes of `due`, at their step counts.
    #[cold]
    #[inline(never)]
    fn anchor(
        (ctx, h): (L::Ctx, f64),
        waves: &[[Wave; LANES]],
        phasors: &mut [Phasor<L>],
        (steps, origin): (L, L),
        due: L::Mask,
    ) {
        let (steps, origin) = (steps.to_array(), origin.to_array());
        for (d, waves) in waves.iter().enumerate() {
            let (mut cos, mut sin) = (phasors[d].cos.to_array(), phasors[d].sin.to_array());
            for l in 0..LANES {
                if L::get(due, l) {
                    let p = Phasor::at_step(&waves[l], origin[l], h, steps[l]);
                    (cos[l], sin[l]) = (p.cos, p.sin);
                }
            }
            phasors[d] = Phasor {
                cos: L::from_array(ctx, cos),
                sin: L::from_array(ctx, sin),
            };
        }
    }

    /// Steps every live lane until one needs attention (or `cancel` is set: it is looked at
    /// every few thousand steps); the step that found it is left in `next`, not taken.
    #[inline(always)]
    fn block<const EULER: bool, const MUSCLES: u8>(&mut self, cancel: Option<&Cancel>) -> Stop<L> {
        let (n, ctx) = (self.shape.n, self.ctx);
        let (zero, one) = (L::splat(ctx, 0.0), L::splat(ctx, 1.0));
        let end = L::splat(ctx, self.settings.steps() as f64);
        let stop_at_rest = L::flag(ctx, self.settings.stop_at_rest);
        let (h, live, origin) = (self.k.h, self.live, self.origin);
        let (mut steps, mut rest_since) = (self.steps, self.rest_since);
        let drives = !self.waves.is_empty();
        let (k_anchor, mut until_anchor) = if drives {
            (L::splat(ctx, ANCHOR_EVERY as f64), self.sync_phasors())
        } else {
            (zero, zero)
        };
        // The two row sets trade places by reference each step; `flipped` says whether they
        // have to trade back at the end.
        let (mut now, mut next) = (&mut self.now, &mut self.next);
        let mut flipped = false;
        let every = cancel.map_or(u64::MAX, |_| poll_interval(n));
        let mut until_poll = every;
        let stop = loop {
            let t = origin + steps * h;
            // The drives at each lane's step, added on their nodes in the model's order
            // (`FixedStep::pass`).
            for nodes in &self.shape.drive_nodes {
                for &i in nodes {
                    self.drive[i] = zero;
                }
            }
            for (nodes, p) in self.shape.drive_nodes.iter().zip(&self.phasors) {
                for &i in nodes {
                    self.drive[i] = self.drive[i] + p.cos;
                }
            }
            let (shape, k, drive) = (&self.shape, &self.k, &self.drive);
            // No copy for a known node count here: unrolled, the eight-lane pass spills
            // registers and runs slower (measured with `cargo bench -p larvamech`).
            let out = kernel::step::<L, EULER, MUSCLES>(shape, n, k, &[], drive, now, next);
            // Each live lane notes whether its state is at rest (`Tally::note_rest`).
            let noted = L::select(
                out.at_rest,
                L::select(rest_since.is_nan(), t, rest_since),
                L::splat(ctx, f64::NAN),
            );
            rest_since = L::select(live, noted, rest_since);
            let resting = live & out.at_rest & stop_at_rest;
            let at_end = live & !resting & !steps.lt(end);
            let suspect = live & !resting & !at_end & out.probe.non_finite();
            if L::any(resting | at_end | suspect) {
                break Stop {
                    resting,
                    at_end,
                    suspect,
                    cancelled: false,
                };
            }
            until_poll -= 1;
            if until_poll == 0 {
                until_poll = every;
                if cancel.is_some_and(Cancel::is_cancelled) {
                    break Stop::cancelled(ctx);
                }
            }
            std::mem::swap(&mut now, &mut next);
            flipped = !flipped;
            steps = steps + L::select(live, one, zero);
            if drives {
                // Each phasor one step on (`Phasor::next`): turned, or anchored where the lane's
                // new step count is a multiple of ANCHOR_EVERY. (Lanes without a body turn and
                // anchor zeros.)
                for (p, r) in self.phasors.iter_mut().zip(&self.turns) {
                    *p = drive::turn(*p, *r);
                }
                until_anchor = until_anchor - one;
                let due = until_anchor.eq(zero);
                if L::any(due) {
                    Self::anchor(
                        (ctx, self.settings.dt),
                        &self.waves,
                        &mut self.phasors,
                        (steps, origin),
                        due,
                    );
                    until_anchor = L::select(due, k_anchor, until_anchor);
                }
            }
        };
        if flipped {
            std::mem::swap(&mut self.now, &mut self.next);
        }
        (self.steps, self.rest_since) = (steps, rest_since);
        stop
    }

    /// Deals with the lanes a block stopped for: ends the runs that are over (and frees their
    /// lanes), takes the pending step on every other lane, and returns the finished results.
    fn settle(&mut self, stop: Stop<L>) -> Vec<(usize, RunResult)> {
        let (h, ctx) = (self.settings.dt, self.ctx);
        let mut continuing = self.live;
        for l in 0..LANES {
            if !L::get(self.live, l) {
                continue;
            }
            let ended = if L::get(stop.resting, l) {
                Some(Termination::AtRest)
            } else if L::get(stop.at_end, l) {
                Some(Termination::Completed)
            } else if stop.cancelled {
                Some(Termination::Cancelled)
            } else if L::get(stop.suspect, l) {
                // Positions first, then velocities, as the one-body path looks; dated by the
                // state that is not finite, one step on.
                first_non_finite(
                    get(self.origin, l) + (get(self.steps, l) + 1.0) * h,
                    &lane(&self.next.x, l),
                    &lane(&self.next.v, l),
                )
                .map(Termination::Diverged)
            } else {
                None
            };
            if ended.is_some() {
                self.done[l] = ended;
                L::set(&mut continuing, l, false);
            }
        }
        // The pending step is kept where the run goes on.
        for (rows, take) in self
            .now
            .vectors_mut()
            .into_iter()
            .zip(self.next.vectors_mut())
        {
            merge(rows, take, continuing);
        }
        self.steps = self.steps + L::select(continuing, L::splat(ctx, 1.0), L::splat(ctx, 0.0));
        let mut finished = Vec::new();
        for l in 0..LANES {
            if L::get(self.live, l)
                && !L::get(continuing, l)
                && let Some(body) = self.body[l].take()
            {
                finished.push((body, self.result(l)));
                self.unload(l);
            }
        }
        finished
    }

    /// The result of the body in lane `l`.
    fn result(&self, l: usize) -> RunResult {
        let model = self.models[l].expect("lane holds a body");
        let steps = get(self.steps, l);
        let state = State {
            t: get(self.origin, l) + steps * self.settings.dt,
            x: lane(&self.now.x, l),
            v: lane(&self.now.v, l),
            memory: Vec::new(),
        };
        let acc = &self.now.ledger;
        let accumulated = Accumulators {
            viscous: lane(&acc.viscous, l),
            muscle: lane(&acc.muscle, l),
            friction: lane(&acc.friction, l),
            drive: lane(&acc.drive, l),
        };
        let energy = accumulated
            .ledger(self.opened[l], self.settings.dt)
            .report(model, &state);
        let rest = get(self.rest_since, l);
        RunResult {
            termination: self.done[l].clone().unwrap_or(Termination::Completed),
            centre_of_mass_displacement: state.centre_of_mass() - self.initial_com[l],
            steps: steps as u64,
            events: 0,
            movements_per_node: lane(&self.now.movements, l)
                .into_iter()
                .map(|m| m as u64)
                .collect(),
            rest_time: (!rest.is_nan()).then_some(rest),
            energy,
            state,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        BodyParams, Drive, FrictionParams, ModelParams, NoRecord, Passive, PositiveFeedback,
        Topology, run,
    };

    /// Both lane types (the portable arrays, and AVX-512 registers where the CPU has them) give
    /// the one-body results, whatever the shape; `tests/batch_equals_one_body.rs` covers the
    /// public entry point, which takes only the best lane type of the CPU it runs on.
    #[test]
    fn every_lane_type_gives_the_one_body_bits() {
        let feedback = PositiveFeedback::new(0.3).unwrap();
        for topology in Topology::ALL {
            for (pinned, drive) in [(vec![], false), (vec![3], false), (vec![], true)] {
                let models: Vec<Model> = (0..11)
                    .map(|k| {
                        Model::new(ModelParams {
                            body: BodyParams {
                                nodes: 9,
                                topology,
                                pinned: pinned.clone(),
                            },
                            friction: FrictionParams {
                                gamma: if k % 3 == 0 { 0.0 } else { 0.9 },
                                gamma_fb: 0.3 + 0.05 * k as f64,
                                gamma_ks: 0.1,
                            },
                            zeta: 0.02 * k as f64,
                            muscle_limit: 0.2,
                            drives: if drive {
                                vec![Drive {
                                    nodes: vec![0, 4],
                                    amplitude: 0.4,
                                    omega: 0.9 + 0.1 * k as f64,
                                    phase: 0.0,
                                }]
                            } else {
                                vec![]
                            },
                        })
                        .unwrap()
                    })
                    .collect();
                let controllers: Vec<&dyn Controller> = (0..models.len())
                    .map(|k| {
                        if k % 2 == 0 {
                            &Passive as &dyn Controller
                        } else {
                            &feedback
                        }
                    })
                    .collect();
                let states: Vec<State> = models
                    .iter()
                    .enumerate()
                    .map(|(k, m)| {
                        let mut x = vec![0.0; 9];
                        x[8] = -0.5 - 0.1 * k as f64;
                        x[0] = if topology == Topology::Rigid {
                            x[8]
                        } else {
                            0.0
                        };
                        for &i in &pinned {
                            x[i] = 0.0;
                        }
                        State::new(m, x, vec![0.0; 9]).unwrap()
                    })
                    .collect();
                let settings = RunSettings {
                    t_end: 6.0,
                    record_every: 50,
                    stop_at_rest: !drive,
                    ..RunSettings::default()
                };
                let refs: Vec<&Model> = models.iter().collect();
                let one: Vec<String> = (0..models.len())
                    .map(|k| {
                        let r = run(
                            &models[k],
                            controllers[k],
                            states[k].clone(),
                            settings,
                            &mut NoRecord,
                        );
                        format!("{:?}", r.unwrap())
                    })
                    .collect();
                let show = |rs: Vec<RunResult>| -> Vec<String> {
                    rs.iter().map(|r| format!("{r:?}")).collect()
                };
                let portable =
                    run_chunk::<F8>((), refs[0], &refs, &controllers, &states, settings, None);
                assert_eq!(
                    show(portable),
                    one,
                    "{topology}, pinned {pinned:?}, drive {drive}"
                );
                // Each register type this CPU has, against the one-body bits.
                #[cfg(target_arch = "x86_64")]
                macro_rules! same_bits {
                    ($lanes:ty) => {
                        if let Some(ctx) = <$lanes>::available() {
                            let lanes = run_chunk::<$lanes>(
                                ctx,
                                refs[0],
                                &refs,
                                &controllers,
                                &states,
                                settings,
                                None,
                            );
                            assert_eq!(
                                show(lanes),
                                one,
                                "{}: {topology}, pinned {pinned:?}, drive {drive}",
                                stringify!($lanes)
                            );
                        }
                    };
                }
                #[cfg(target_arch = "x86_64")]
                same_bits!(crate::simd::ymm::Y8);
                #[cfg(target_arch = "x86_64")]
                same_bits!(crate::simd::zmm::Z8);
            }
        }
        #[cfg(target_arch = "x86_64")]
        for (available, name) in [
            (crate::simd::ymm::Y8::available().is_some(), "AVX2: its Y8"),
            (
                crate::simd::zmm::Z8::available().is_some(),
                "AVX-512: its Z8",
            ),
        ] {
            if !available {
                eprintln!("not available on this CPU, {name} batch lanes were skipped");
            }
        }
    }
}
