//! Integrators: how a state is advanced in time (MODEL.md §4).
//!
//! An [`Integrator`] advances a [`State`] it does not own towards a target time, updating the
//! run's [`Tally`] (ledger, movements, rest) as it goes, and says why it stopped ([`Advance`]).
//! The fixed-step schemes take steps of `dt` and land on targets that are whole multiples of it;
//! an event-driven integrator will advance from event to event and land on any target time, so
//! the trait speaks of target times, not of steps.

use crate::control::Controller;
use crate::error::{Divergence, Field, ParamError, Quantity, check};
use crate::ledger::Tally;
use crate::model::Model;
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
}

impl Scheme {
    /// All schemes.
    pub const ALL: [Scheme; 2] = [Scheme::Euler, Scheme::Symplectic];

    /// The lower-case name used in configs.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Euler => "euler",
            Scheme::Symplectic => "symplectic",
        }
    }

    /// An integrator of this scheme with time step `dt` for `model`.
    pub fn integrator(self, model: &Model, dt: f64) -> Result<Box<dyn Integrator>, ParamError> {
        Ok(Box::new(FixedStep::new(self, model, dt)?))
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
            .ok_or_else(|| format!("unknown scheme `{s}`: expected one of euler, symplectic"))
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
    at_rest: bool,
    // Scratch, one entry per node (per segment for `u`): no allocation once built.
    u: Vec<f64>,
    spring: Vec<f64>,
    viscous: Vec<f64>,
    muscle: Vec<f64>,
    drive: Vec<f64>,
    friction: Vec<f64>,
    accel: Vec<f64>,
    x_new: Vec<f64>,
    v_new: Vec<f64>,
}

impl FixedStep {
    /// A fixed-step integrator for `model` with step `dt`, finite and `> 0`.
    pub fn new(scheme: Scheme, model: &Model, dt: f64) -> Result<Self, ParamError> {
        check(
            dt.is_finite() && dt > 0.0,
            Field::Dt,
            dt,
            "must be finite and > 0",
        )?;
        let n = model.nodes();
        let zeros = || vec![0.0; n];
        Ok(FixedStep {
            scheme,
            dt,
            origin: None,
            n: 0,
            evaluated: false,
            at_rest: false,
            u: vec![0.0; model.segments().len()],
            spring: zeros(),
            viscous: zeros(),
            muscle: zeros(),
            drive: zeros(),
            friction: zeros(),
            accel: zeros(),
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
        let model = sys.model;
        let (x, v) = (&state.x[..], &state.v[..]);
        sys.controller.tensions(model, state.t, x, v, &mut self.u);
        model.clamp_tensions(&mut self.u);

        let two_zeta = 2.0 * model.zeta();
        for buf in [
            &mut self.spring,
            &mut self.viscous,
            &mut self.muscle,
            &mut self.drive,
        ] {
            buf.fill(0.0);
        }
        // Each segment pushes its tail node by its tension T = s + 2ζ ṡ + u and its head node
        // by -T: this is -D2 x - 2ζ D2 ẋ + B u without forming D2 (MODEL.md §2).
        for (seg, &uj) in model.segments().iter().zip(&self.u) {
            let (a, b) = (seg.tail, seg.head);
            let s = x[b] - x[a];
            let c = two_zeta * (v[b] - v[a]);
            self.spring[a] += s;
            self.spring[b] -= s;
            self.viscous[a] += c;
            self.viscous[b] -= c;
            self.muscle[a] += uj;
            self.muscle[b] -= uj;
        }
        for drive in model.drives() {
            let f = drive.force(state.t);
            for &i in &drive.nodes {
                self.drive[i] += f;
            }
        }

        let friction = model.friction();
        let total = |i: usize, s: &Self| s.spring[i] + s.viscous[i] + s.muscle[i] + s.drive[i];
        let mut at_rest = true;
        let pair = model.rigid_pair();
        for i in 0..model.nodes() {
            if model.is_pinned(i) || pair.is_some_and(|(p, q)| i == p || i == q) {
                self.friction[i] = 0.0;
                self.accel[i] = 0.0;
                continue;
            }
            let f = total(i, self);
            let g = friction.force(v[i], f);
            self.friction[i] = g.force;
            self.accel[i] = if g.stuck { 0.0 } else { f + g.force };
            at_rest &= g.stuck;
        }
        if let Some((p, q)) = pair
            && !model.is_pinned(p)
        {
            // Head and tail are one body of mass 2 (MODEL.md §1): average their forces and
            // apply the friction table once; each node contributes its own band, so the pair
            // holds twice the force of one node.
            let f = 0.5 * (total(p, self) + total(q, self));
            let g = friction.force(v[p], f);
            let a = if g.stuck { 0.0 } else { f + g.force };
            self.friction[p] = g.force;
            self.friction[q] = g.force;
            self.accel[p] = a;
            self.accel[q] = a;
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
        let model = sys.model;
        let h = self.dt;
        let stick = model.friction().is_active();
        for i in 0..model.nodes() {
            let v = state.v[i];
            let raw = v + h * self.accel[i];
            let stops = stick && v != 0.0 && (raw == 0.0 || (raw > 0.0) != (v > 0.0));
            self.v_new[i] = if stops { 0.0 } else { raw };
        }
        for i in 0..model.nodes() {
            let moving = match self.scheme {
                Scheme::Euler => state.v[i],
                Scheme::Symplectic => self.v_new[i],
            };
            self.x_new[i] = state.x[i] + h * moving;
        }
        if let Some(d) = first_non_finite(state.t, &self.x_new, &self.v_new) {
            return Err(d);
        }

        let ledger = &mut tally.ledger;
        for i in 0..model.nodes() {
            let (v, v_new) = (state.v[i], self.v_new[i]);
            let v_mean = 0.5 * (v + v_new);
            ledger.viscous -= h * self.viscous[i] * v_mean;
            ledger.muscle_work += h * self.muscle[i] * v_mean;
            ledger.drive_work += h * self.drive[i] * v_mean;
            // The stick rule's velocity jump is the impulse of static friction.
            let impulse = v_new - (v + h * self.accel[i]);
            ledger.friction -= (h * self.friction[i] + impulse) * v_mean;
            if v == 0.0 && v_new != 0.0 {
                tally.movements[i] += 1;
            }
        }
        std::mem::swap(&mut state.x, &mut self.x_new);
        std::mem::swap(&mut state.v, &mut self.v_new);
        self.n += 1;
        state.t = self.origin.unwrap_or(0.0) + self.n as f64 * h;
        tally.steps += 1;
        Ok(())
    }
}

fn first_non_finite(t: f64, x: &[f64], v: &[f64]) -> Option<Divergence> {
    // One cheap test on the sums first: the common case is all finite.
    if x.iter().chain(v).sum::<f64>().is_finite() {
        return None;
    }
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
    // The sum can overflow while every entry is finite; then this is no divergence.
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
