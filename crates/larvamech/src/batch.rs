//! Many bodies at once: the fixed-step schemes in structure-of-arrays form.
//!
//! Bodies of one node count, topology, pinned set and drive layout are packed [`LANES`] to a
//! chunk, lane `l` of every array belonging to body `l`: `x[i][l]` is node `i` of body `l`. Each
//! step is the same sequence of operations as [`FixedStep`](crate::FixedStep), written lane-wise
//! with the friction table and the stick rule as masks and selects (no branches on the data),
//! on eight-lane arrays (`src/lanes.rs`); the step runs under `pulp`'s run-time dispatch, so
//! those become AVX-512 instructions on a CPU that has them (AVX2 or SSE2 otherwise). Because the operations and
//! their order are those of the one-body path (no fused multiply–add), every result is
//! bit-for-bit the one [`run`](crate::run) gives.
//!
//! A chunk stops stepping once all its bodies are done (at rest with `stop_at_rest`, diverged,
//! or at `t_end`). Chunks are independent: callers spread them over threads.

use crate::control::{ControlLaw, Controller};
use crate::error::{Divergence, Quantity};
use crate::integrator::Scheme;
use crate::lanes::{F8, M8};
use crate::ledger::{Ledger, Tally};
use crate::model::Model;
use crate::run::{RunResult, RunSettings, Termination};
use crate::state::State;

/// Bodies per chunk: eight `f64` lanes fill one AVX-512 register.
pub const LANES: usize = 8;

type V = [f64; LANES];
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
        for (body, result) in chunk.step() {
            results[body] = Some(result);
        }
    }
    Ok(results
        .into_iter()
        .map(|r| r.expect("every body ran"))
        .collect())
}

#[inline(always)]
fn splat(v: f64) -> V {
    [v; LANES]
}

/// The friction table's four thresholds, lane-wise.
struct Table {
    forward_static: W,
    backward_static: W,
    forward_kinetic: W,
    backward_kinetic: W,
}

impl Table {
    /// The friction table lane-wise, branch-free: returns (friction, acceleration, stuck mask),
    /// the same decisions as [`Friction::force`](crate::Friction::force).
    #[inline(always)]
    fn apply(&self, v: W, f: W) -> (W, W, M8) {
        let zero = W::splat(0.0);
        // At rest unless strictly positive or negative: NaN counts as at rest, as in the
        // one-body table (where neither comparison holds).
        let rest = v.simd_eq(zero) | v.is_nan();
        let forward = v.simd_gt(zero) | (rest & f.simd_gt(self.forward_static));
        let backward = !forward & (v.simd_lt(zero) | (rest & f.simd_lt(-self.backward_static)));
        let stuck = !(forward | backward);
        let g = forward.select(
            -self.forward_kinetic,
            backward.select(self.backward_kinetic, -f),
        );
        let a = stuck.select(zero, f + g);
        (g, a, stuck)
    }
}

/// The running terms of every lane's ledger, lane-wise.
#[derive(Debug, Clone, Copy)]
struct Accumulated {
    viscous: W,
    friction: W,
    muscle_work: W,
    drive_work: W,
}

impl Default for Accumulated {
    fn default() -> Self {
        let zero = W::splat(0.0);
        Accumulated {
            viscous: zero,
            friction: zero,
            muscle_work: zero,
            drive_work: zero,
        }
    }
}

impl Accumulated {
    /// Lane `l` starts from `ledger`'s terms.
    fn reset(&mut self, l: usize, ledger: &Ledger) {
        self.viscous.0[l] = ledger.viscous;
        self.friction.0[l] = ledger.friction;
        self.muscle_work.0[l] = ledger.muscle_work;
        self.drive_work.0[l] = ledger.drive_work;
    }
    /// Lane `l`'s ledger: `opened`'s initial energy and the accumulated terms.
    fn ledger(&self, l: usize, opened: Ledger) -> Ledger {
        Ledger {
            viscous: self.viscous.0[l],
            friction: self.friction.0[l],
            muscle_work: self.muscle_work.0[l],
            drive_work: self.drive_work.0[l],
            ..opened
        }
    }
}

/// [`Chunk::evaluate`] compiled for the instruction set found at run time.
struct Evaluate<'c, 'a>(&'c mut Chunk<'a>);

impl pulp::WithSimd for Evaluate<'_, '_> {
    type Output = [bool; LANES];
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        self.0.evaluate()
    }
}

/// [`Chunk::commit`] compiled for the instruction set found at run time.
struct Commit<'c, 'a>(&'c mut Chunk<'a>, f64);

impl pulp::WithSimd for Commit<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        self.0.commit(self.1)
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
    n: usize,
    segments: usize,
    ring: bool,
    pinned: Vec<bool>,
    pair: Option<(usize, usize)>,
    drive_nodes: Vec<Vec<usize>>,
    // Per-lane parameters.
    two_zeta: V,
    beta: V,
    feedback: [bool; LANES],
    limit: V,
    forward_static: V,
    backward_static: V,
    forward_kinetic: V,
    backward_kinetic: V,
    stick: [bool; LANES],
    drive_amplitude: Vec<V>,
    drive_omega: Vec<V>,
    drive_phase: Vec<V>,
    // State and scratch, node- (or segment-) major.
    x: Vec<W>,
    v: Vec<W>,
    x_new: Vec<W>,
    v_new: Vec<W>,
    /// The step's mean velocity `(ẋ + ẋ')/2` of each row.
    mean: Vec<W>,
    u: Vec<W>,
    damper: Vec<W>,
    tension: Vec<W>,
    drive: Vec<V>,
    force: Vec<W>,
    friction: Vec<W>,
    accel: Vec<W>,
    // Per-lane bookkeeping.
    /// Each lane's ledger as opened (its `initial`); the running terms are in `accumulated`.
    ledger: [Ledger; LANES],
    accumulated: Accumulated,
    movements: Vec<W>,
    rest_since: [Option<f64>; LANES],
    steps: [u64; LANES],
    t: [f64; LANES],
    /// Each lane's start time (the one-body path keeps time as start + steps·dt).
    origin: [f64; LANES],
    done: [Option<Termination>; LANES],
    initial_com: [f64; LANES],
}

impl<'a> Chunk<'a> {
    /// A chunk for bodies shaped like `first`, every lane empty.
    fn empty(first: &'a Model, settings: RunSettings) -> Self {
        let n = first.nodes();
        let segments = first.segments().len();
        let drives = first.drives().len();
        let zero_rows = |k: usize| vec![W::splat(0.0); k];
        Chunk {
            body: [None; LANES],
            models: [None; LANES],
            settings,
            arch: pulp::Arch::new(),
            n,
            segments,
            ring: segments == n,
            pinned: first.pinned_mask().to_vec(),
            pair: first.rigid_pair(),
            drive_nodes: first.drives().iter().map(|d| d.nodes.clone()).collect(),
            two_zeta: splat(0.0),
            beta: splat(0.0),
            feedback: [false; LANES],
            limit: splat(0.0),
            forward_static: splat(0.0),
            backward_static: splat(0.0),
            forward_kinetic: splat(0.0),
            backward_kinetic: splat(0.0),
            stick: [false; LANES],
            drive_amplitude: vec![splat(0.0); drives],
            drive_omega: vec![splat(0.0); drives],
            drive_phase: vec![splat(0.0); drives],
            x: zero_rows(n),
            v: zero_rows(n),
            x_new: zero_rows(n),
            v_new: zero_rows(n),
            mean: zero_rows(n),
            u: zero_rows(segments),
            damper: zero_rows(segments),
            tension: zero_rows(segments),
            drive: vec![splat(0.0); drives],
            force: zero_rows(n),
            friction: zero_rows(n),
            accel: zero_rows(n),
            ledger: [Ledger::default(); LANES],
            accumulated: Accumulated::default(),
            movements: zero_rows(n),
            rest_since: [None; LANES],
            steps: [0; LANES],
            t: [0.0; LANES],
            origin: [0.0; LANES],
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
        let set = |rows: &mut [W], values: &[f64]| {
            for (row, &value) in rows.iter_mut().zip(values) {
                let mut lanes = row.to_array();
                lanes[l] = value;
                *row = W::new(lanes);
            }
        };
        set(&mut self.x, &initial.x);
        set(&mut self.v, &initial.v);
        let (feedback, beta) = feedback_gain(controller).expect("checked by check_batchable");
        let f = model.friction_params();
        self.feedback[l] = feedback;
        self.beta[l] = beta;
        self.two_zeta[l] = 2.0 * model.zeta();
        self.limit[l] = model.muscle_limit();
        self.forward_static[l] = f.gamma_fb * f.gamma;
        self.backward_static[l] = f.gamma;
        self.forward_kinetic[l] = f.gamma_fb * f.gamma_ks * f.gamma;
        self.backward_kinetic[l] = f.gamma_ks * f.gamma;
        self.stick[l] = model.friction().is_active();
        for (d, drive) in model.drives().iter().enumerate() {
            self.drive_amplitude[d][l] = drive.amplitude;
            self.drive_omega[d][l] = drive.omega;
            self.drive_phase[d][l] = drive.phase;
        }
        let tally = Tally::open(model, initial);
        self.ledger[l] = tally.ledger;
        self.accumulated.reset(l, &tally.ledger);
        let counts: Vec<f64> = tally.movements.iter().map(|&m| m as f64).collect();
        set(&mut self.movements, &counts);
        self.rest_since[l] = None;
        self.steps[l] = 0;
        self.t[l] = initial.t;
        self.origin[l] = initial.t;
        self.done[l] = None;
        self.initial_com[l] = initial.centre_of_mass();
        self.body[l] = Some(index);
        self.models[l] = Some(model);
    }

    /// One step of every live lane; returns the bodies that finished, with their results,
    /// and frees their lanes.
    fn step(&mut self) -> Vec<(usize, RunResult)> {
        let total = self.settings.steps();
        let h = self.settings.dt;
        let arch = self.arch;
        let at_rest = arch.dispatch(Evaluate(self));
        let mut finished = Vec::new();
        for l in 0..LANES {
            if self.done[l].is_some() {
                continue;
            }
            let t = self.t[l];
            if !at_rest[l] {
                self.rest_since[l] = None;
            } else if self.rest_since[l].is_none() {
                self.rest_since[l] = Some(t);
            }
            if self.settings.stop_at_rest && at_rest[l] {
                self.done[l] = Some(Termination::AtRest);
            } else if self.steps[l] >= total {
                self.done[l] = Some(Termination::Completed);
            }
        }
        arch.dispatch(Commit(self, h));
        for l in 0..LANES {
            if self.done[l].is_some()
                && let Some(body) = self.body[l].take()
            {
                finished.push((body, self.result(l)));
            }
        }
        finished
    }

    /// Forces and friction at each lane's time; returns which lanes are at rest.
    ///
    /// Each row of eight lanes is loaded into SIMD registers ([`W`]) and every decision is a
    /// mask and a select, in the one-body path's order of operations.
    #[inline(always)]
    fn evaluate(&mut self) -> [bool; LANES] {
        let (n, segments, body) = (self.n, self.segments, self.n - 1);
        let zero = W::splat(0.0);
        let (beta, limit, two_zeta) =
            (W::new(self.beta), W::new(self.limit), W::new(self.two_zeta));
        let feedback = M8::from_flags(self.feedback);
        // Muscle tensions: u = clamp(-β ṡ, 0, d) for feedback lanes, 0 for passive ones (the
        // same operations as PositiveFeedback::tensions and Model::clamp_tensions); then each
        // segment's damper force and total tension, as in FixedStep::evaluate.
        // Disjoint borrows of the rows, taken once: the loops then index plain slices.
        let (x, v) = (&self.x[..n], &self.v[..n]);
        let (us, dampers, tension) = (
            &mut self.u[..segments],
            &mut self.damper[..segments],
            &mut self.tension[..segments],
        );
        for j in 0..segments {
            let b = if j + 1 == n { 0 } else { j + 1 };
            let (xa, xb, va, vb) = (x[j], x[b], v[j], v[b]);
            let raw = -beta * (vb - va);
            let clamped = raw
                .simd_lt(zero)
                .select(zero, raw.simd_gt(limit).select(limit, raw));
            let u = feedback.select(clamped, zero);
            let c = two_zeta * (vb - va);
            us[j] = u;
            dampers[j] = c;
            tension[j] = ((xb - xa) + c) + u;
        }
        let link = if self.ring {
            tension[segments - 1]
        } else {
            zero
        };
        let force = &mut self.force[..n];
        force[0] = tension[0] - link;
        force[body] = link - tension[body - 1];
        for i in 1..body {
            force[i] = tension[i] - tension[i - 1];
        }
        for d in 0..self.drive.len() {
            let (amp, omega, phase) = (
                &self.drive_amplitude[d],
                &self.drive_omega[d],
                &self.drive_phase[d],
            );
            // std's cos, lane by lane, so that the force is the one-body path's to the bit.
            let t = &self.t;
            self.drive[d] = std::array::from_fn(|l| amp[l] * (omega[l] * t[l] + phase[l]).cos());
            let f = W::new(self.drive[d]);
            for &i in &self.drive_nodes[d] {
                self.force[i] += f;
            }
        }

        let table = Table {
            forward_static: W::new(self.forward_static),
            backward_static: W::new(self.backward_static),
            forward_kinetic: W::new(self.forward_kinetic),
            backward_kinetic: W::new(self.backward_kinetic),
        };
        let mut at_rest = zero.simd_eq(zero);
        let (p_skip, q_skip) = self.pair.unwrap_or((usize::MAX, usize::MAX));
        for i in 0..n {
            if self.pinned[i] || i == p_skip || i == q_skip {
                self.friction[i] = zero;
                self.accel[i] = zero;
                continue;
            }
            let (g, a, stuck) = table.apply(self.v[i], self.force[i]);
            self.friction[i] = g;
            self.accel[i] = a;
            at_rest &= stuck;
        }
        if let Some((p, q)) = self.pair
            && !self.pinned[p]
        {
            let f = W::splat(0.5) * (self.force[p] + self.force[q]);
            let (g, a, stuck) = table.apply(self.v[p], f);
            self.friction[p] = g;
            self.friction[q] = g;
            self.accel[p] = a;
            self.accel[q] = a;
            at_rest &= stuck;
        }
        at_rest.flags()
    }

    #[inline(always)]
    fn commit(&mut self, h: f64) {
        let n = self.n;
        let symplectic = self.settings.scheme == Scheme::Symplectic;
        let (zero, hw) = (W::splat(0.0), W::splat(h));
        let stick = M8::from_flags(self.stick);
        let half = W::splat(0.5);
        let mut finite = zero.simd_eq(zero);
        // One pass over the rows: the step, the finiteness test, the mean velocity and the
        // friction power (summed in row order, as the one-body path sums its nodes).
        let mut friction = zero;
        for i in 0..n {
            let (x, v, a) = (self.x[i], self.v[i], self.accel[i]);
            let raw = v + hw * a;
            let stops = stick
                & v.simd_ne(zero)
                & (raw.simd_eq(zero) | (raw.simd_gt(zero) ^ v.simd_gt(zero)));
            let v_new = stops.select(zero, raw);
            let x_new = x + hw * if symplectic { v_new } else { v };
            finite = finite & x_new.is_finite() & v_new.is_finite();
            self.v_new[i] = v_new;
            self.x_new[i] = x_new;
            let mean = half * (v + v_new);
            self.mean[i] = mean;
            let impulse = v_new - raw;
            friction -= (hw * self.friction[i] + impulse) * mean;
        }
        // Only lanes that may have diverged are searched, positions first, then velocities, as
        // the one-body path does.
        let finite = finite.flags();
        for l in 0..LANES {
            if finite[l] || self.done[l].is_some() {
                continue;
            }
            let bad = (0..n)
                .find(|&i| !self.x_new[i].to_array()[l].is_finite())
                .map(|i| (i, Quantity::Position, self.x_new[i].to_array()[l]))
                .or_else(|| {
                    (0..n)
                        .find(|&i| !self.v_new[i].to_array()[l].is_finite())
                        .map(|i| (i, Quantity::Velocity, self.v_new[i].to_array()[l]))
                });
            if let Some((node, quantity, value)) = bad {
                self.done[l] = Some(Termination::Diverged(Divergence {
                    t: self.t[l],
                    node,
                    quantity,
                    value,
                }));
            }
        }
        let live_flags: [bool; LANES] = std::array::from_fn(|l| self.done[l].is_none());
        let live = M8::from_flags(live_flags);

        // The ledger, with the step's mean velocity, in the one-body path's order of sums.
        let (mut viscous, mut muscle) = (zero, zero);
        let mean = &self.mean[..n];
        for j in 0..self.segments {
            let b = if j + 1 == n { 0 } else { j + 1 };
            let rate = mean[b] - mean[j];
            viscous += self.damper[j] * rate;
            muscle -= self.u[j] * rate;
        }
        let one = W::splat(1.0);
        for i in 0..n {
            let (v, v_new) = (self.v[i], self.v_new[i]);
            let started = live & v.simd_eq(zero) & v_new.simd_ne(zero);
            // Counted in f64 lanes: exact below 2^53 movements.
            self.movements[i] += started.select(one, zero);
            self.x[i] = live.select(self.x_new[i], self.x[i]);
            self.v[i] = live.select(v_new, v);
        }
        // Accumulated lane-wise: each lane does the one-body path's `ledger.x += h * power`.
        let acc = &mut self.accumulated;
        acc.viscous = live.select(acc.viscous + hw * viscous, acc.viscous);
        acc.muscle_work = live.select(acc.muscle_work + hw * muscle, acc.muscle_work);
        acc.friction = live.select(acc.friction + friction, acc.friction);
        for (d, nodes) in self.drive_nodes.iter().enumerate() {
            // `Iterator::sum` of f64 starts from -0.0.
            let mut speed = W::splat(-0.0);
            for &i in nodes {
                speed += self.mean[i];
            }
            let work = hw * W::new(self.drive[d]) * speed;
            acc.drive_work = live.select(acc.drive_work + work, acc.drive_work);
        }
        for l in 0..LANES {
            if !live_flags[l] {
                continue;
            }
            self.steps[l] += 1;
            self.t[l] = self.origin[l] + self.steps[l] as f64 * h;
        }
    }

    /// The result of the body in lane `l`.
    fn result(&self, l: usize) -> RunResult {
        let model = self.models[l].expect("lane holds a body");
        let state = State {
            t: self.t[l],
            x: (0..self.n).map(|i| self.x[i].to_array()[l]).collect(),
            v: (0..self.n).map(|i| self.v[i].to_array()[l]).collect(),
        };
        let energy = self
            .accumulated
            .ledger(l, self.ledger[l])
            .report(model, &state);
        RunResult {
            termination: self.done[l].clone().unwrap_or(Termination::Completed),
            centre_of_mass_displacement: state.centre_of_mass() - self.initial_com[l],
            steps: self.steps[l],
            events: 0,
            movements_per_node: (0..self.n)
                .map(|i| self.movements[i].to_array()[l] as u64)
                .collect(),
            rest_time: self.rest_since[l],
            energy,
            state,
        }
    }
}
