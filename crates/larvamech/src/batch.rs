//! Many bodies at once: the fixed-step schemes in structure-of-arrays form.
//!
//! Bodies of one node count, topology, pinned set and drive layout are packed [`LANES`] to a
//! chunk, lane `l` of every array belonging to body `l`: `x[i][l]` is node `i` of body `l`. Each
//! step is the same sequence of operations as [`FixedStep`](crate::FixedStep), written lane-wise
//! with the friction table and the stick rule as masks and selects (no branches on the data),
//! so the compiler turns the inner loops into SIMD instructions. Because the operations and
//! their order are those of the one-body path (no fused multiply–add), every result is
//! bit-for-bit the one [`run`](crate::run) gives.
//!
//! A chunk stops stepping once all its bodies are done (at rest with `stop_at_rest`, diverged,
//! or at `t_end`). Chunks are independent: callers spread them over threads.

use crate::control::{ControlLaw, Controller};
use crate::error::{Divergence, Quantity};
use crate::integrator::Scheme;
use crate::ledger::{Ledger, Tally};
use crate::model::Model;
use crate::run::{RunResult, RunSettings, Termination};
use crate::state::State;

/// Bodies per chunk: eight `f64` lanes fill one AVX-512 register.
pub const LANES: usize = 8;

type V = [f64; LANES];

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
    check_batchable(models, controllers)?;
    let mut results = Vec::with_capacity(models.len());
    for start in (0..models.len()).step_by(LANES) {
        let end = (start + LANES).min(models.len());
        let mut chunk = Chunk::new(
            &models[start..end],
            &controllers[start..end],
            &initial[start..end],
            settings,
        );
        chunk.run();
        results.extend(chunk.finish());
    }
    Ok(results)
}

#[inline(always)]
fn splat(v: f64) -> V {
    [v; LANES]
}

/// One chunk of up to [`LANES`] bodies.
struct Chunk<'a> {
    models: Vec<&'a Model>,
    settings: RunSettings,
    used: usize,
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
    x: Vec<V>,
    v: Vec<V>,
    x_new: Vec<V>,
    v_new: Vec<V>,
    u: Vec<V>,
    damper: Vec<V>,
    tension: Vec<V>,
    drive: Vec<V>,
    force: Vec<V>,
    friction: Vec<V>,
    accel: Vec<V>,
    // Per-lane bookkeeping.
    ledger: [Ledger; LANES],
    movements: Vec<[u64; LANES]>,
    rest_since: [Option<f64>; LANES],
    steps: [u64; LANES],
    t: [f64; LANES],
    done: [Option<Termination>; LANES],
    initial_com: [f64; LANES],
}

impl<'a> Chunk<'a> {
    fn new(
        models: &[&'a Model],
        controllers: &[&dyn Controller],
        initial: &[State],
        settings: RunSettings,
    ) -> Self {
        let first = models[0];
        let n = first.nodes();
        let segments = first.segments().len();
        let used = models.len();
        let lane = |f: &dyn Fn(usize) -> f64| -> V {
            let mut out = [0.0; LANES];
            for (l, o) in out.iter_mut().enumerate().take(used) {
                *o = f(l);
            }
            out
        };
        let nodes = |f: &dyn Fn(&State) -> &Vec<f64>| -> Vec<V> {
            (0..n).map(|i| lane(&|l| f(&initial[l])[i])).collect()
        };
        let mut feedback = [false; LANES];
        let mut stick = [false; LANES];
        let mut ledger = [Ledger::default(); LANES];
        let mut movements = vec![[0u64; LANES]; n];
        let mut initial_com = [0.0; LANES];
        let mut gains = [0.0; LANES];
        for l in 0..used {
            let (fb, beta) = feedback_gain(controllers[l]).expect("checked by check_batchable");
            feedback[l] = fb;
            gains[l] = beta;
            stick[l] = models[l].friction().is_active();
            let tally = Tally::open(models[l], &initial[l]);
            ledger[l] = tally.ledger;
            for i in 0..n {
                movements[i][l] = tally.movements[i];
            }
            initial_com[l] = initial[l].centre_of_mass();
        }
        let friction = |l: usize| models[l].friction_params();
        let drives = first.drives().len();
        Chunk {
            settings,
            used,
            n,
            segments,
            ring: segments == n,
            pinned: first.pinned_mask().to_vec(),
            pair: first.rigid_pair(),
            drive_nodes: first.drives().iter().map(|d| d.nodes.clone()).collect(),
            two_zeta: lane(&|l| 2.0 * models[l].zeta()),
            beta: gains,
            feedback,
            limit: lane(&|l| models[l].muscle_limit()),
            forward_static: lane(&|l| friction(l).gamma_fb * friction(l).gamma),
            backward_static: lane(&|l| friction(l).gamma),
            forward_kinetic: lane(&|l| {
                friction(l).gamma_fb * friction(l).gamma_ks * friction(l).gamma
            }),
            backward_kinetic: lane(&|l| friction(l).gamma_ks * friction(l).gamma),
            stick,
            drive_amplitude: (0..drives)
                .map(|d| lane(&|l| models[l].drives()[d].amplitude))
                .collect(),
            drive_omega: (0..drives)
                .map(|d| lane(&|l| models[l].drives()[d].omega))
                .collect(),
            drive_phase: (0..drives)
                .map(|d| lane(&|l| models[l].drives()[d].phase))
                .collect(),
            x: nodes(&|s| &s.x),
            v: nodes(&|s| &s.v),
            x_new: vec![splat(0.0); n],
            v_new: vec![splat(0.0); n],
            u: vec![splat(0.0); segments],
            damper: vec![splat(0.0); segments],
            tension: vec![splat(0.0); segments],
            drive: vec![splat(0.0); drives],
            force: vec![splat(0.0); n],
            friction: vec![splat(0.0); n],
            accel: vec![splat(0.0); n],
            ledger,
            movements,
            rest_since: [None; LANES],
            steps: [0; LANES],
            t: [0.0; LANES],
            done: std::array::from_fn(|l| (l >= used).then_some(Termination::Completed)),
            initial_com,
            models: models.to_vec(),
        }
    }

    fn run(&mut self) {
        let total = self.settings.steps();
        let h = self.settings.dt;
        let mut step = 0u64;
        loop {
            let t = step as f64 * h;
            let at_rest = self.evaluate(t);
            for l in 0..self.used {
                if self.done[l].is_some() {
                    continue;
                }
                if !at_rest[l] {
                    self.rest_since[l] = None;
                } else if self.rest_since[l].is_none() {
                    self.rest_since[l] = Some(t);
                }
                if self.settings.stop_at_rest && at_rest[l] {
                    self.done[l] = Some(Termination::AtRest);
                } else if step >= total {
                    self.done[l] = Some(Termination::Completed);
                }
            }
            if self.done.iter().all(Option::is_some) {
                return;
            }
            self.commit(t, h);
            step += 1;
        }
    }

    /// Forces and friction at time `t`; returns which lanes are at rest.
    fn evaluate(&mut self, t: f64) -> [bool; LANES] {
        let (n, segments, body) = (self.n, self.segments, self.n - 1);
        // Muscle tensions: u = clamp(-β ṡ, 0, d) for feedback lanes, 0 for passive ones (the
        // same operations as PositiveFeedback::tensions and Model::clamp_tensions).
        for j in 0..segments {
            let (a, b) = (j, if j + 1 == n { 0 } else { j + 1 });
            let (va, vb) = (&self.v[a], &self.v[b]);
            let u = &mut self.u[j];
            for l in 0..LANES {
                let raw = -self.beta[l] * (vb[l] - va[l]);
                let clamped = if raw < 0.0 {
                    0.0
                } else if raw > self.limit[l] {
                    self.limit[l]
                } else {
                    raw
                };
                u[l] = if self.feedback[l] { clamped } else { 0.0 };
            }
        }
        for j in 0..segments {
            let (a, b) = (j, if j + 1 == n { 0 } else { j + 1 });
            for l in 0..LANES {
                let c = self.two_zeta[l] * (self.v[b][l] - self.v[a][l]);
                self.damper[j][l] = c;
                self.tension[j][l] = (self.x[b][l] - self.x[a][l]) + c + self.u[j][l];
            }
        }
        for l in 0..LANES {
            self.force[0][l] = self.tension[0][l]
                - if self.ring {
                    self.tension[body][l]
                } else {
                    0.0
                };
            self.force[body][l] = if self.ring {
                self.tension[body][l]
            } else {
                0.0
            } - self.tension[body - 1][l];
        }
        for i in 1..body {
            for l in 0..LANES {
                self.force[i][l] = self.tension[i][l] - self.tension[i - 1][l];
            }
        }
        for d in 0..self.drive.len() {
            for l in 0..LANES {
                self.drive[d][l] = self.drive_amplitude[d][l]
                    * (self.drive_omega[d][l] * t + self.drive_phase[d][l]).cos();
            }
            for &i in &self.drive_nodes[d] {
                for l in 0..LANES {
                    self.force[i][l] += self.drive[d][l];
                }
            }
        }

        let mut at_rest = [true; LANES];
        let (p_skip, q_skip) = self.pair.unwrap_or((usize::MAX, usize::MAX));
        for i in 0..n {
            if self.pinned[i] || i == p_skip || i == q_skip {
                self.friction[i] = splat(0.0);
                self.accel[i] = splat(0.0);
                continue;
            }
            let (g, a, stuck) = self.table(&self.v[i], &self.force[i]);
            self.friction[i] = g;
            self.accel[i] = a;
            for l in 0..LANES {
                at_rest[l] &= stuck[l];
            }
        }
        if let Some((p, q)) = self.pair
            && !self.pinned[p]
        {
            let mut f = [0.0; LANES];
            for l in 0..LANES {
                f[l] = 0.5 * (self.force[p][l] + self.force[q][l]);
            }
            let (g, a, stuck) = self.table(&self.v[p], &f);
            self.friction[p] = g;
            self.friction[q] = g;
            self.accel[p] = a;
            self.accel[q] = a;
            for l in 0..LANES {
                at_rest[l] &= stuck[l];
            }
        }
        at_rest
    }

    /// The friction table lane-wise: (friction, acceleration, stuck), branch-free.
    #[inline(always)]
    fn table(&self, v: &V, f: &V) -> (V, V, [bool; LANES]) {
        let mut g = [0.0; LANES];
        let mut a = [0.0; LANES];
        let mut stuck = [false; LANES];
        for l in 0..LANES {
            // At rest unless strictly positive or negative: NaN counts as at rest, as in the
            // one-body table (where neither comparison holds).
            let rest = v[l] == 0.0 || v[l].is_nan();
            let forward = v[l] > 0.0 || (rest && f[l] > self.forward_static[l]);
            let backward = !forward && (v[l] < 0.0 || (rest && f[l] < -self.backward_static[l]));
            let s = !forward && !backward;
            g[l] = if forward {
                -self.forward_kinetic[l]
            } else if backward {
                self.backward_kinetic[l]
            } else {
                -f[l]
            };
            a[l] = if s { 0.0 } else { f[l] + g[l] };
            stuck[l] = s;
        }
        (g, a, stuck)
    }

    fn commit(&mut self, t: f64, h: f64) {
        let n = self.n;
        let symplectic = self.settings.scheme == Scheme::Symplectic;
        for i in 0..n {
            for l in 0..LANES {
                let v = self.v[i][l];
                let raw = v + h * self.accel[i][l];
                let stops = self.stick[l] && v != 0.0 && (raw == 0.0 || (raw > 0.0) != (v > 0.0));
                let v_new = if stops { 0.0 } else { raw };
                self.v_new[i][l] = v_new;
                self.x_new[i][l] = self.x[i][l] + h * if symplectic { v_new } else { v };
            }
        }
        for l in 0..self.used {
            if self.done[l].is_some() {
                continue;
            }
            // The one-body path checks positions first, then velocities.
            let bad = (0..n)
                .find(|&i| !self.x_new[i][l].is_finite())
                .map(|i| (i, Quantity::Position, self.x_new[i][l]))
                .or_else(|| {
                    (0..n)
                        .find(|&i| !self.v_new[i][l].is_finite())
                        .map(|i| (i, Quantity::Velocity, self.v_new[i][l]))
                });
            if let Some((node, quantity, value)) = bad {
                self.done[l] = Some(Termination::Diverged(Divergence {
                    t,
                    node,
                    quantity,
                    value,
                }));
            }
        }
        let live: [bool; LANES] = std::array::from_fn(|l| self.done[l].is_none());
        let mean = |x: &Vec<V>, y: &Vec<V>, i: usize, l: usize| 0.5 * (x[i][l] + y[i][l]);
        let mut viscous = [0.0; LANES];
        let mut muscle = [0.0; LANES];
        for j in 0..self.segments {
            let (a, b) = (j, if j + 1 == n { 0 } else { j + 1 });
            for l in 0..LANES {
                let rate = mean(&self.v, &self.v_new, b, l) - mean(&self.v, &self.v_new, a, l);
                viscous[l] += self.damper[j][l] * rate;
                muscle[l] -= self.u[j][l] * rate;
            }
        }
        let mut friction = [0.0; LANES];
        for i in 0..n {
            for l in 0..LANES {
                let impulse = self.v_new[i][l] - (self.v[i][l] + h * self.accel[i][l]);
                friction[l] -=
                    (h * self.friction[i][l] + impulse) * mean(&self.v, &self.v_new, i, l);
            }
        }
        for l in 0..self.used {
            if !live[l] {
                continue;
            }
            let ledger = &mut self.ledger[l];
            ledger.viscous += h * viscous[l];
            ledger.muscle_work += h * muscle[l];
            for (d, nodes) in self.drive_nodes.iter().enumerate() {
                ledger.drive_work += h
                    * self.drive[d][l]
                    * nodes
                        .iter()
                        .map(|&i| mean(&self.v, &self.v_new, i, l))
                        .sum::<f64>();
            }
            ledger.friction += friction[l];
            for i in 0..n {
                if self.v[i][l] == 0.0 && self.v_new[i][l] != 0.0 {
                    self.movements[i][l] += 1;
                }
            }
            self.steps[l] += 1;
            self.t[l] = 0.0 + self.steps[l] as f64 * h;
        }
        for i in 0..n {
            for l in 0..LANES {
                if live[l] {
                    self.x[i][l] = self.x_new[i][l];
                    self.v[i][l] = self.v_new[i][l];
                }
            }
        }
    }

    fn finish(self) -> Vec<RunResult> {
        (0..self.used)
            .map(|l| {
                let state = State {
                    t: self.t[l],
                    x: (0..self.n).map(|i| self.x[i][l]).collect(),
                    v: (0..self.n).map(|i| self.v[i][l]).collect(),
                };
                let energy = self.ledger[l].report(self.models[l], &state);
                RunResult {
                    termination: self.done[l].clone().unwrap_or(Termination::Completed),
                    centre_of_mass_displacement: state.centre_of_mass() - self.initial_com[l],
                    steps: self.steps[l],
                    events: 0,
                    movements_per_node: (0..self.n).map(|i| self.movements[i][l]).collect(),
                    rest_time: self.rest_since[l],
                    energy,
                    state,
                }
            })
            .collect()
    }
}
