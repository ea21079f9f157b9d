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

use crate::control::{ControlLaw, Controller};
use crate::integrator::Scheme;
use crate::kernel::{self, Accumulators, Coefficients, Lane, Rows, Shape, muscles};
use crate::lanes::{F8, M8};
use crate::ledger::{Ledger, Tally};
use crate::model::Model;
use crate::run::{RunResult, RunSettings, Termination};
use crate::state::State;

/// Bodies per chunk: eight `f64` lanes fill one AVX-512 register.
pub const LANES: usize = 8;

/// Eight lanes: one AVX-512 register in the dispatched step (`src/lanes.rs`).
type W = F8;

/// Why a set of bodies cannot be run as one batch.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BatchError {
    /// The bodies differ in node count, topology, pinned nodes or drive layout.
    #[error("body {index} cannot share a batch with body 0: {what} differs")]
    Incompatible {
        /// The first body that differs.
        index: usize,
        /// What differs.
        what: &'static str,
    },
    /// A controller that is neither passive nor strain-rate feedback.
    #[error(
        "body {index} has a controller the batched engine does not know (only passive and positive feedback batch)"
    )]
    UnsupportedController {
        /// The body.
        index: usize,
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

/// Whether `controller` can run in a batch, and its gain (0 for passive).
fn feedback_gain(controller: &dyn Controller) -> Option<(bool, f64)> {
    match controller.law() {
        ControlLaw::Passive => Some((false, 0.0)),
        ControlLaw::StrainRateFeedback { beta } => Some((true, beta)),
        ControlLaw::General => None,
    }
}

/// Checks that `models` and `controllers` can share batches.
pub fn check_batchable(
    models: &[&Model],
    controllers: &[&dyn Controller],
) -> Result<(), BatchError> {
    let Some(first) = models.first() else {
        return Ok(());
    };
    for (index, (m, c)) in models.iter().zip(controllers).enumerate() {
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
        if feedback_gain(*c).is_none() {
            return Err(BatchError::UnsupportedController { index });
        }
    }
    Ok(())
}

/// Runs every body with `settings` (shared: scheme, step, duration, stopping), as
/// [`run`](crate::run) with [`NoRecord`](crate::NoRecord) would, and returns the results in order.
pub fn run_batch(
    models: &[&Model],
    controllers: &[&dyn Controller],
    initial: &[State],
    settings: RunSettings,
) -> Result<Vec<RunResult>, BatchError> {
    if models.len() != controllers.len() || models.len() != initial.len() {
        return Err(BatchError::Lengths {
            models: models.len(),
            controllers: controllers.len(),
            states: initial.len(),
        });
    }
    if !settings.scheme.is_fixed_step() {
        return Err(BatchError::UnsupportedScheme(settings.scheme));
    }
    check_batchable(models, controllers)?;
    let Some(first) = models.first() else {
        return Ok(Vec::new());
    };
    // One chunk, refilled: a lane whose body is done takes the next body at once, so bodies
    // that come to rest (or diverge) early stop costing time.
    let mut chunk = Chunk::empty(first, settings);
    let mut results: Vec<Option<RunResult>> = vec![None; models.len()];
    let mut next = 0;
    loop {
        for l in 0..LANES {
            if chunk.body[l].is_none() && next < models.len() {
                chunk.load(l, next, models[next], controllers[next], &initial[next]);
                next += 1;
            }
        }
        if chunk.body.iter().all(Option::is_none) {
            break;
        }
        let arch = chunk.arch;
        let stop = arch.dispatch(Block(&mut chunk));
        for (body, result) in chunk.settle(stop) {
            results[body] = Some(result);
        }
    }
    Ok(results
        .into_iter()
        .map(|r| r.expect("every body ran"))
        .collect())
}

/// Why a block of steps ended: the lanes that need attention before the next step is kept.
#[derive(Debug, Clone, Copy)]
struct Stop {
    /// At rest, with stopping at rest asked for.
    resting: M8,
    /// At the end of the run.
    at_end: M8,
    /// The new state may not be finite.
    suspect: M8,
}

/// [`Chunk::block`] compiled for the instruction set found at run time.
struct Block<'c, 'a>(&'c mut Chunk<'a>);

impl pulp::WithSimd for Block<'_, '_> {
    type Output = Stop;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Stop {
        let euler = self.0.settings.scheme == Scheme::Euler;
        match (euler, self.0.feedback) {
            (true, false) => self.0.block::<true, { muscles::NONE }>(),
            (false, false) => self.0.block::<false, { muscles::NONE }>(),
            (true, true) => self.0.block::<true, { muscles::FEEDBACK }>(),
            (false, true) => self.0.block::<false, { muscles::FEEDBACK }>(),
        }
    }
}

/// One chunk of up to [`LANES`] bodies.
struct Chunk<'a> {
    /// The body in each lane, by its index in the input, and its model.
    body: [Option<usize>; LANES],
    models: [Option<&'a Model>; LANES],
    settings: RunSettings,
    /// The SIMD instruction set found at run time (AVX-512 here): the step is compiled for it.
    arch: pulp::Arch,
    shape: Shape,
    drive_nodes: Vec<Vec<usize>>,
    /// Each lane's coefficients, as `Coefficients::of` gives them for its body.
    k: Coefficients<W>,
    /// Whether any lane has had strain-rate feedback (the others have `u = 0`).
    feedback: bool,
    drive_amplitude: Vec<W>,
    drive_omega: Vec<W>,
    drive_phase: Vec<W>,
    /// The state and running counts now, and after the step being taken.
    now: Rows<W>,
    next: Rows<W>,
    /// Drive force on each node.
    drive: Vec<W>,
    // Per-lane bookkeeping.
    /// Lanes holding a body that is still running.
    live: M8,
    /// Each lane's ledger as opened (its `initial`).
    opened: [Ledger; LANES],
    /// Since when each lane has been at rest; NaN if it is not.
    rest_since: W,
    /// Steps taken, and the start time: a lane's time is `origin + steps·dt`, as on the
    /// one-body path.
    steps: W,
    origin: W,
    done: [Option<Termination>; LANES],
    initial_com: [f64; LANES],
}

/// Lane `l` of every row in `rows` set from `values`.
fn set_lane(rows: &mut [W], l: usize, values: impl IntoIterator<Item = f64>) {
    for (row, value) in rows.iter_mut().zip(values) {
        row.0[l] = value;
    }
}

/// Every row of `rows`: `take` where `m` is set, else as it is.
fn merge(rows: &mut [W], take: &[W], m: M8) {
    for (row, &t) in rows.iter_mut().zip(take) {
        *row = m.select(t, *row);
    }
}

/// Calls `f` on each row vector of `rows` with the matching one of `other`.
fn each_row(rows: &mut Rows<W>, other: &Rows<W>, mut f: impl FnMut(&mut [W], &[W])) {
    f(&mut rows.x, &other.x);
    f(&mut rows.v, &other.v);
    f(&mut rows.movements, &other.movements);
    let (a, b) = (&mut rows.ledger, &other.ledger);
    f(&mut a.viscous, &b.viscous);
    f(&mut a.muscle, &b.muscle);
    f(&mut a.friction, &b.friction);
    f(&mut a.drive, &b.drive);
}

impl<'a> Chunk<'a> {
    /// A chunk for bodies shaped like `first`, every lane empty.
    fn empty(first: &'a Model, settings: RunSettings) -> Self {
        let shape = Shape::of(first);
        let drives = first.drives().len();
        let zero = W::splat(0.0);
        let no = M8::from_flags([false; LANES]);
        Chunk {
            body: [None; LANES],
            models: [None; LANES],
            settings,
            arch: pulp::Arch::new(),
            drive_nodes: first.drives().iter().map(|d| d.nodes.clone()).collect(),
            k: Coefficients {
                h: W::splat(settings.dt),
                two_zeta: zero,
                neg_beta: zero,
                limit: zero,
                feedback: no,
                forward_static: zero,
                neg_backward_static: zero,
                neg_forward_kinetic: zero,
                backward_kinetic: zero,
                stick: no,
            },
            feedback: false,
            drive_amplitude: vec![zero; drives],
            drive_omega: vec![zero; drives],
            drive_phase: vec![zero; drives],
            now: Rows::zeros(&shape),
            next: Rows::zeros(&shape),
            drive: vec![zero; shape.n],
            shape,
            live: no,
            opened: [Ledger::default(); LANES],
            rest_since: W::splat(f64::NAN),
            steps: zero,
            origin: zero,
            done: std::array::from_fn(|_| Some(Termination::Completed)),
            initial_com: [0.0; LANES],
        }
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
        let (feedback, beta) = feedback_gain(controller).expect("checked by check_batchable");
        let c = Coefficients::of(model, self.settings.dt, feedback.then_some(beta));
        let k = &mut self.k;
        for (lanes, value) in [
            (&mut k.two_zeta, c.two_zeta),
            (&mut k.neg_beta, c.neg_beta),
            (&mut k.limit, c.limit),
            (&mut k.forward_static, c.forward_static),
            (&mut k.neg_backward_static, c.neg_backward_static),
            (&mut k.neg_forward_kinetic, c.neg_forward_kinetic),
            (&mut k.backward_kinetic, c.backward_kinetic),
        ] {
            lanes.0[l] = value;
        }
        k.feedback.set(l, c.feedback);
        k.stick.set(l, c.stick);
        self.feedback |= c.feedback;
        for (d, drive) in model.drives().iter().enumerate() {
            self.drive_amplitude[d].0[l] = drive.amplitude;
            self.drive_omega[d].0[l] = drive.omega;
            self.drive_phase[d].0[l] = drive.phase;
        }
        let tally = Tally::open(model, initial);
        self.opened[l] = tally.ledger;
        // Both row sets: a lane is wholly this body's, whichever set the next step reads.
        for rows in [&mut self.now, &mut self.next] {
            set_lane(&mut rows.x, l, initial.x.iter().copied());
            set_lane(&mut rows.v, l, initial.v.iter().copied());
            set_lane(
                &mut rows.movements,
                l,
                tally.movements.iter().map(|&m| m as f64),
            );
            let acc = &mut rows.ledger;
            for row in [
                &mut acc.viscous,
                &mut acc.muscle,
                &mut acc.friction,
                &mut acc.drive,
            ] {
                set_lane(row, l, std::iter::repeat(0.0));
            }
        }
        self.rest_since.0[l] = f64::NAN;
        self.steps.0[l] = 0.0;
        self.origin.0[l] = initial.t;
        self.live.set(l, true);
        self.done[l] = None;
        self.initial_com[l] = initial.centre_of_mass();
        self.body[l] = Some(index);
        self.models[l] = Some(model);
    }

    /// Empties lane `l`: zero state and coefficients, so that it computes nothing that could
    /// slow the others (no NaN, no subnormal) until a body is loaded.
    fn unload(&mut self, l: usize) {
        for rows in [&mut self.now, &mut self.next] {
            let zeros = rows.clone();
            each_row(rows, &zeros, |r, _| set_lane(r, l, std::iter::repeat(0.0)));
        }
        let k = &mut self.k;
        for lanes in [
            &mut k.two_zeta,
            &mut k.neg_beta,
            &mut k.limit,
            &mut k.forward_static,
            &mut k.neg_backward_static,
            &mut k.neg_forward_kinetic,
            &mut k.backward_kinetic,
        ] {
            lanes.0[l] = 0.0;
        }
        k.feedback.set(l, false);
        k.stick.set(l, false);
        for d in 0..self.drive_nodes.len() {
            self.drive_amplitude[d].0[l] = 0.0;
            self.drive_omega[d].0[l] = 0.0;
            self.drive_phase[d].0[l] = 0.0;
        }
        self.live.set(l, false);
        self.models[l] = None;
    }

    /// Steps every live lane until one needs attention; the step that found it is left in
    /// `next`, not taken.
    #[inline(always)]
    fn block<const EULER: bool, const MUSCLES: u8>(&mut self) -> Stop {
        let n = self.shape.n;
        let (zero, one) = (W::splat(0.0), W::splat(1.0));
        let end = W::splat(self.settings.steps() as f64);
        let stop_at_rest = W::flag(self.settings.stop_at_rest);
        let (h, live, origin) = (self.k.h, self.live, self.origin);
        let (mut steps, mut rest_since) = (self.steps, self.rest_since);
        // The two row sets trade places by reference each step; `flipped` says whether they
        // have to trade back at the end.
        let (mut now, mut next) = (&mut self.now, &mut self.next);
        let mut flipped = false;
        let stop = loop {
            let t = origin + steps * h;
            for (d, nodes) in self.drive_nodes.iter().enumerate() {
                for &i in nodes {
                    self.drive[i] = zero;
                }
                let (amp, omega, phase) = (
                    &self.drive_amplitude[d].0,
                    &self.drive_omega[d].0,
                    &self.drive_phase[d].0,
                );
                // std's cos, lane by lane, so that the force is `Drive::force`'s to the bit.
                let f = W::new(std::array::from_fn(|l| {
                    amp[l] * (omega[l] * t.0[l] + phase[l]).cos()
                }));
                for &i in nodes {
                    self.drive[i] += f;
                }
            }
            let (shape, k, drive) = (&self.shape, &self.k, &self.drive);
            // No copy for a known node count here: unrolled, the eight-lane pass spills
            // registers and runs slower (measured with `cargo bench -p larvamech`).
            let out = kernel::step::<W, EULER, MUSCLES>(shape, n, k, &[], drive, now, next);
            // Each live lane notes whether its state is at rest (`Tally::note_rest`).
            let noted = out.at_rest.select(
                rest_since.is_nan().select(t, rest_since),
                W::splat(f64::NAN),
            );
            rest_since = live.select(noted, rest_since);
            let resting = live & out.at_rest & stop_at_rest;
            let at_end = live & !resting & !steps.simd_lt(end);
            let suspect = live & !resting & !at_end & !out.probe.is_finite();
            if (resting | at_end | suspect).any() {
                break Stop {
                    resting,
                    at_end,
                    suspect,
                };
            }
            std::mem::swap(&mut now, &mut next);
            flipped = !flipped;
            steps += live.select(one, zero);
        };
        if flipped {
            std::mem::swap(&mut self.now, &mut self.next);
        }
        (self.steps, self.rest_since) = (steps, rest_since);
        stop
    }

    /// Deals with the lanes a block stopped for: ends the runs that are over (and frees their
    /// lanes), takes the pending step on every other lane, and returns the finished results.
    fn settle(&mut self, stop: Stop) -> Vec<(usize, RunResult)> {
        let h = self.settings.dt;
        let mut continuing = self.live;
        for l in 0..LANES {
            if !self.live.get(l) {
                continue;
            }
            let t = self.origin.0[l] + self.steps.0[l] * h;
            let ended = if stop.resting.get(l) {
                Some(Termination::AtRest)
            } else if stop.at_end.get(l) {
                Some(Termination::Completed)
            } else if stop.suspect.get(l) {
                // Positions first, then velocities, as the one-body path looks.
                let lane = |rows: &[W]| rows.iter().map(|r| r.0[l]).collect::<Vec<f64>>();
                crate::integrator::first_non_finite(t, &lane(&self.next.x), &lane(&self.next.v))
                    .map(Termination::Diverged)
            } else {
                None
            };
            if ended.is_some() {
                self.done[l] = ended;
                continuing.set(l, false);
            }
        }
        // The pending step is kept where the run goes on.
        each_row(&mut self.now, &self.next, |rows, take| {
            merge(rows, take, continuing)
        });
        self.steps += continuing.select(W::splat(1.0), W::splat(0.0));
        let mut finished = Vec::new();
        for l in 0..LANES {
            if self.live.get(l)
                && !continuing.get(l)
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
        let lane = |rows: &[W]| rows.iter().map(|r| r.0[l]).collect::<Vec<f64>>();
        let steps = self.steps.0[l];
        let state = State {
            t: self.origin.0[l] + steps * self.settings.dt,
            x: lane(&self.now.x),
            v: lane(&self.now.v),
        };
        let acc = &self.now.ledger;
        let accumulated = Accumulators {
            viscous: lane(&acc.viscous),
            muscle: lane(&acc.muscle),
            friction: lane(&acc.friction),
            drive: lane(&acc.drive),
        };
        let energy = accumulated
            .ledger(self.opened[l], self.settings.dt)
            .report(model, &state);
        let rest = self.rest_since.0[l];
        RunResult {
            termination: self.done[l].clone().unwrap_or(Termination::Completed),
            centre_of_mass_displacement: state.centre_of_mass() - self.initial_com[l],
            steps: steps as u64,
            events: 0,
            movements_per_node: lane(&self.now.movements)
                .into_iter()
                .map(|m| m as u64)
                .collect(),
            rest_time: (!rest.is_nan()).then_some(rest),
            energy,
            state,
        }
    }
}
