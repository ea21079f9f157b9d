//! Integrators: how a state is advanced in time (MODEL.md §4).
//!
//! An [`Integrator`] advances a [`State`] it does not own towards a target time, updating the
//! run's [`Tally`] (ledger, movements, rest) as it goes, and says why it stopped ([`Advance`]).
//! The fixed-step schemes take steps of `dt` and land on targets that are whole multiples of it;
//! an event-driven integrator will advance from event to event and land on any target time, so
//! the trait speaks of target times, not of steps.

use crate::control::{ControlLaw, Controller};
use crate::error::{Divergence, Field, ParamError, Quantity, check};
use crate::exact::Exact;
use crate::ledger::Tally;
use crate::model::Model;
use crate::run::RunSettings;
use crate::state::State;
use std::fmt;
use std::str::FromStr;

/// The integration schemes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Scheme {
    /// Forward Euler, the paper's scheme: `x' = x + h ẋ`, `ẋ' = ẋ + h ẍ`.
    Euler,
    /// Semi-implicit (symplectic) Euler: `ẋ' = ẋ + h ẍ`, then `x' = x + h ẋ'`. The default: it
    /// keeps the energy ledger balanced where forward Euler gains energy.
    #[default]
    Symplectic,
    /// The exact event-driven solution of the piecewise-linear system ([`Exact`]): no time
    /// step; `dt` only sets the sample grid.
    Exact,
}

impl Scheme {
    /// All schemes.
    pub const ALL: [Scheme; 3] = [Scheme::Euler, Scheme::Symplectic, Scheme::Exact];
    /// The fixed-step schemes ([`FixedStep`]).
    pub const FIXED_STEP: [Scheme; 2] = [Scheme::Euler, Scheme::Symplectic];

    /// The lower-case name used in configs.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Euler => "euler",
            Scheme::Symplectic => "symplectic",
            Scheme::Exact => "exact",
        }
    }

    /// Whether this is a fixed-step scheme (`euler`, `symplectic`).
    pub fn is_fixed_step(self) -> bool {
        self != Scheme::Exact
    }

    /// An integrator of this scheme for `model` under `controller` with `settings` (the time step
    /// of the fixed-step schemes; the event limit of `exact`). `exact` refuses controllers that
    /// are not piecewise linear.
    pub fn integrator(
        self,
        model: &Model,
        controller: &dyn Controller,
        settings: &RunSettings,
    ) -> Result<Box<dyn Integrator>, ParamError> {
        Ok(match self {
            Scheme::Euler | Scheme::Symplectic => {
                Box::new(FixedStep::new(self, model, settings.dt)?)
            }
            Scheme::Exact => Box::new(Exact::with_max_events(
                model,
                controller,
                settings.max_events,
            )?),
        })
    }
}

impl fmt::Display for Scheme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Scheme {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Scheme::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                format!("unknown scheme `{s}`: expected one of euler, symplectic, exact")
            })
    }
}

/// The problem an integrator solves: a model and the controller acting on it.
#[derive(Clone, Copy)]
pub struct System<'a> {
    /// The body.
    pub model: &'a Model,
    /// Its muscles' controller.
    pub controller: &'a dyn Controller,
}

/// Why [`Integrator::advance`] returned.
#[derive(Debug, Clone, PartialEq)]
pub enum Advance {
    /// The state is at the target time.
    Reached,
    /// The body came to rest (and stopping at rest was asked for); the state is where it did.
    AtRest,
    /// The next state would not have been finite; the state is the last finite one.
    Diverged(Divergence),
    /// An event-driven integrator met more events than allowed (or chattered: events without
    /// time advancing); the state is where it stopped.
    TooManyEvents {
        /// Time reached.
        t: f64,
        /// Events located so far.
        events: u64,
    },
}

/// Advances a state in time.
pub trait Integrator: Send {
    /// Which scheme this is.
    fn scheme(&self) -> Scheme;

    /// Advances `state` to `t_target` (or less, if the body comes to rest and `stop_at_rest` is
    /// set, or the run diverges), accumulating the ledger, movements and rest into `tally`. The
    /// integrator also notes in `tally` whether the state it stops at is at rest.
    fn advance(
        &mut self,
        system: System<'_>,
        state: &mut State,
        tally: &mut Tally,
        t_target: f64,
        stop_at_rest: bool,
    ) -> Advance;
}

/// Forward Euler or semi-implicit Euler with the stick rule of MODEL.md §4.
///
/// One step: evaluate every force at the start of the step — spring, damper, muscle (clamped into
/// `[0, d]`), drive, then friction from the table (for `rigid`, once for the head–tail pair on the
/// average of their forces); form `ẋ' = ẋ + h ẍ`; stop every node that was sliding and whose
/// velocity would be zero or reversed (only when `γ > 0`: without friction there is nothing to
/// stop it, and the table gives `G = 0`); then form `x'`.
///
/// Time is kept as `t0 + n·dt` from the integer step count, so long runs do not drift.
///
/// The ledger integrates each power with the step's average velocity `(ẋ + ẋ')/2` (the
/// trapezoid rule); the velocity removed by the stick rule is the stiction impulse and is
/// charged to friction. What is left unbalanced is then only the integrator's own error.
#[derive(Debug, Clone)]
pub struct FixedStep {
    scheme: Scheme,
    dt: f64,
    origin: Option<f64>,
    n: u64,
    /// Whether the scratch holds the forces of the current state.
    evaluated: bool,
    /// The controller's law, read once per [`Integrator::advance`].
    law: ControlLaw,
    at_rest: bool,
    // Scratch: no allocation once built.
    /// Clamped muscle tension of each segment.
    u: Vec<f64>,
    /// Damper force `2ζ ṡ_j` of each segment.
    damper: Vec<f64>,
    /// Total tension `s_j + 2ζ ṡ_j + u_j` of each segment.
    tension: Vec<f64>,
    /// Force of each drive at the start of the step.
    drive: Vec<f64>,
    /// Total non-friction force on each node.
    force: Vec<f64>,
    /// Friction force on each node.
    friction: Vec<f64>,
    accel: Vec<f64>,
    /// Mean velocity of the step, `(ẋ + ẋ')/2`.
    v_mean: Vec<f64>,
    x_new: Vec<f64>,
    v_new: Vec<f64>,
}

impl FixedStep {
    /// A fixed-step integrator for `model` with step `dt`, finite and `> 0`.
    pub fn new(scheme: Scheme, model: &Model, dt: f64) -> Result<Self, ParamError> {
        check(
            scheme.is_fixed_step(),
            Field::Scheme,
            scheme,
            "a fixed-step integrator is euler or symplectic",
        )?;
        check(
            dt.is_finite() && dt > 0.0,
            Field::Dt,
            dt,
            "must be finite and > 0",
        )?;
        let n = model.nodes();
        let segments = model.segments().len();
        let zeros = || vec![0.0; n];
        Ok(FixedStep {
            scheme,
            dt,
            origin: None,
            n: 0,
            evaluated: false,
            law: ControlLaw::General,
            at_rest: false,
            u: vec![0.0; segments],
            damper: vec![0.0; segments],
            tension: vec![0.0; segments],
            drive: vec![0.0; model.drives().len()],
            force: zeros(),
            friction: zeros(),
            accel: zeros(),
            v_mean: zeros(),
            x_new: zeros(),
            v_new: zeros(),
        })
    }

    /// The time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Forces and friction at the start of a step; returns whether the body is at rest.
    fn evaluate(&mut self, sys: System<'_>, state: &State) -> bool {
        // The paper's body has 11 nodes: a copy of the step with that count known at compile
        // time lets the compiler unroll and vectorise its loops (same operations, same bits).
        match sys.model.nodes() {
            11 => self.evaluate_n(sys, state, 11),
            n => self.evaluate_n(sys, state, n),
        }
    }

    #[inline(always)]
    fn evaluate_n(&mut self, sys: System<'_>, state: &State, n: usize) -> bool {
        let model = sys.model;
        let (x, v) = (&state.x[..n], &state.v[..n]);
        match self.law {
            // No tension ever: `u` was zeroed when the integrator was built.
            ControlLaw::Passive => {}
            _ => {
                sys.controller.tensions(model, state.t, x, v, &mut self.u);
                model.clamp_tensions(&mut self.u);
            }
        }

        // Segment j joins node j to node j + 1 (mod N for the ring's link; Model::new builds them
        // so). Each pushes its tail node by its tension T = s + 2ζ ṡ + u and its head node by -T:
        // this is -D2 x - 2ζ D2 ẋ + B u without forming D2 (MODEL.md §2).
        let two_zeta = 2.0 * model.zeta();
        let segments = self.u.len();
        let (tension, damper, u) = (
            &mut self.tension[..segments],
            &mut self.damper[..segments],
            &self.u[..segments],
        );
        let body = n - 1;
        for j in 0..body {
            let c = two_zeta * (v[j + 1] - v[j]);
            damper[j] = c;
            tension[j] = (x[j + 1] - x[j]) + c + u[j];
        }
        if segments == n {
            // The ring's head–tail link.
            damper[body] = two_zeta * (v[0] - v[body]);
            tension[body] = (x[0] - x[body]) + damper[body] + u[body];
        }
        let force = &mut self.force[..n];
        force[0] = tension[0] - if segments == n { tension[body] } else { 0.0 };
        for i in 1..body {
            force[i] = tension[i] - tension[i - 1];
        }
        force[body] = if segments == n { tension[body] } else { 0.0 } - tension[body - 1];
        for (f, drive) in self.drive.iter_mut().zip(model.drives()) {
            *f = drive.force(state.t);
            for &i in &drive.nodes {
                force[i] += *f;
            }
        }

        let friction = model.friction();
        let (g_out, a_out) = (&mut self.friction[..n], &mut self.accel[..n]);
        let mut at_rest = true;
        let pair = model.rigid_pair();
        let (p_skip, q_skip) = pair.unwrap_or((usize::MAX, usize::MAX));
        let pinned = &model.pinned_mask()[..n];
        for i in 0..n {
            if pinned[i] || i == p_skip || i == q_skip {
                g_out[i] = 0.0;
                a_out[i] = 0.0;
                continue;
            }
            let g = friction.force(v[i], force[i]);
            g_out[i] = g.force;
            a_out[i] = if g.stuck { 0.0 } else { force[i] + g.force };
            at_rest &= g.stuck;
        }
        if let Some((p, q)) = pair
            && !model.is_pinned(p)
        {
            // Head and tail are one body of mass 2 (MODEL.md §1): average their forces and
            // apply the friction table once; each node contributes its own band, so the pair
            // holds twice the force of one node.
            let f = 0.5 * (force[p] + force[q]);
            let g = friction.force(v[p], f);
            let a = if g.stuck { 0.0 } else { f + g.force };
            g_out[p] = g.force;
            g_out[q] = g.force;
            a_out[p] = a;
            a_out[q] = a;
            at_rest &= g.stuck;
        }
        at_rest
    }

    /// One step from the evaluated forces.
    fn commit(
        &mut self,
        sys: System<'_>,
        state: &mut State,
        tally: &mut Tally,
    ) -> Result<(), Divergence> {
        match sys.model.nodes() {
            11 => self.commit_n(sys, state, tally, 11),
            n => self.commit_n(sys, state, tally, n),
        }
    }

    #[inline(always)]
    fn commit_n(
        &mut self,
        sys: System<'_>,
        state: &mut State,
        tally: &mut Tally,
        n: usize,
    ) -> Result<(), Divergence> {
        let model = sys.model;
        let h = self.dt;
        let stick = model.friction().is_active();
        let (x, v) = (&state.x[..n], &state.v[..n]);
        let (accel, g) = (&self.accel[..n], &self.friction[..n]);
        let (x_new, v_new, mean) = (
            &mut self.x_new[..n],
            &mut self.v_new[..n],
            &mut self.v_mean[..n],
        );
        let euler = self.scheme == Scheme::Euler;
        // One pass over the nodes: the step, the finiteness test and the friction power (summed
        // in node order), so the data are read once.
        let mut finite = true;
        let mut friction = 0.0;
        for i in 0..n {
            let (vi, ai) = (v[i], accel[i]);
            let raw = vi + h * ai;
            let stops = stick && vi != 0.0 && (raw == 0.0 || (raw > 0.0) != (vi > 0.0));
            let vn = if stops { 0.0 } else { raw };
            let xn = x[i] + h * if euler { vi } else { vn };
            finite &= xn.is_finite() & vn.is_finite();
            v_new[i] = vn;
            x_new[i] = xn;
            // Every power is integrated with the step's mean velocity (ẋ + ẋ')/2.
            let m = 0.5 * (vi + vn);
            mean[i] = m;
            // The stick rule's velocity jump is the impulse of static friction.
            let impulse = vn - raw;
            friction -= (h * g[i] + impulse) * m;
        }
        if !finite && let Some(d) = first_non_finite(state.t, x_new, v_new) {
            return Err(d);
        }
        for ((count, &vi), &vn) in tally.movements[..n].iter_mut().zip(v).zip(&*v_new) {
            *count += u64::from(vi == 0.0 && vn != 0.0);
        }

        let ledger = &mut tally.ledger;
        let segments = self.u.len();
        let (damper, u) = (&self.damper[..segments], &self.u[..segments]);
        let (mut viscous, mut muscle) = (0.0, 0.0);
        for j in 0..n - 1 {
            let stretch_rate = mean[j + 1] - mean[j];
            viscous += damper[j] * stretch_rate;
            muscle -= u[j] * stretch_rate;
        }
        if segments == n {
            // The ring's head–tail link.
            let stretch_rate = mean[0] - mean[n - 1];
            viscous += damper[n - 1] * stretch_rate;
            muscle -= u[n - 1] * stretch_rate;
        }
        ledger.viscous += h * viscous;
        ledger.muscle_work += h * muscle;
        for (f, drive) in self.drive.iter().zip(model.drives()) {
            ledger.drive_work += h * f * drive.nodes.iter().map(|&i| mean[i]).sum::<f64>();
        }
        ledger.friction += friction;
        std::mem::swap(&mut state.x, &mut self.x_new);
        std::mem::swap(&mut state.v, &mut self.v_new);
        self.n += 1;
        state.t = self.origin.unwrap_or(0.0) + self.n as f64 * h;
        tally.steps += 1;
        Ok(())
    }
}

/// The first non-finite position, else the first non-finite velocity.
pub(crate) fn first_non_finite(t: f64, x: &[f64], v: &[f64]) -> Option<Divergence> {
    let bad = |xs: &[f64], quantity| {
        xs.iter()
            .position(|z| !z.is_finite())
            .map(|node| Divergence {
                t,
                node,
                quantity,
                value: xs[node],
            })
    };
    bad(x, Quantity::Position).or_else(|| bad(v, Quantity::Velocity))
}

impl Integrator for FixedStep {
    fn scheme(&self) -> Scheme {
        self.scheme
    }

    fn advance(
        &mut self,
        system: System<'_>,
        state: &mut State,
        tally: &mut Tally,
        t_target: f64,
        stop_at_rest: bool,
    ) -> Advance {
        let origin = *self.origin.get_or_insert(state.t);
        let target = ((t_target - origin) / self.dt).round().max(0.0) as u64;
        self.law = system.controller.law();
        if self.law == ControlLaw::Passive {
            self.u.fill(0.0);
        }
        loop {
            if !self.evaluated {
                self.at_rest = self.evaluate(system, state);
                self.evaluated = true;
                tally.note_rest(state.t, self.at_rest);
            }
            if stop_at_rest && self.at_rest {
                return Advance::AtRest;
            }
            if self.n >= target {
                return Advance::Reached;
            }
            if let Err(d) = self.commit(system, state, tally) {
                return Advance::Diverged(d);
            }
            self.evaluated = false;
        }
    }
}
