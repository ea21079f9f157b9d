//! Muscle controllers: what tension each segment's muscle develops (MODEL.md §2).
//!
//! A controller returns *raw* commands; the model clamps them into `[0, d]` before they act, so
//! the saturation of MODEL.md §2 holds for every controller, including user-written ones.
//!
//! Controllers are memoryless in this version — a function of `(t, x, ẋ)` — which keeps them
//! `Sync` and lets a run re-evaluate them at any sample time. Controllers with internal dynamics
//! (central pattern generators) will carry their own state vector, integrated with the body.

use crate::error::{Field, ParamError, check};
use crate::model::Model;

/// What an integrator may know about a controller's law. The fixed-step integrators only call
/// [`Controller::tensions`]; the exact integrator needs the law to be piecewise linear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlLaw {
    /// No tension, ever.
    Passive,
    /// `u_j = clamp(-β ṡ_j, 0, d)` (paper Eq. 7).
    StrainRateFeedback {
        /// The gain `β`.
        beta: f64,
    },
    /// Anything else (a function of time, or a user-written law).
    General,
}

/// A muscle controller.
pub trait Controller: Send + Sync {
    /// Writes the raw tension command of every segment into `u` (length = segment count) at time
    /// `t` and state `(x, v)`. Called once per step at the start of the step (and once per
    /// recorded sample), so it must not depend on how often it is called.
    fn tensions(&self, model: &Model, t: f64, x: &[f64], v: &[f64], u: &mut [f64]);

    /// The structure of the law, for integrators that exploit it.
    fn law(&self) -> ControlLaw {
        ControlLaw::General
    }

    /// Whether tensions may change while the body is at rest (a time-dependent command). A body
    /// at rest under a controller that is not time-dependent stays at rest.
    fn is_time_dependent(&self) -> bool {
        true
    }
}

/// No muscle activity: the passive body.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Passive;

impl Controller for Passive {
    fn tensions(&self, _: &Model, _: f64, _: &[f64], _: &[f64], u: &mut [f64]) {
        u.fill(0.0);
    }
    fn law(&self) -> ControlLaw {
        ControlLaw::Passive
    }
    fn is_time_dependent(&self) -> bool {
        false
    }
}

/// Segmentally local positive feedback of strain rate, `u_j = clamp(-β ṡ_j, 0, d)` (paper
/// Eq. 7–9): each muscle pulls in proportion to how fast its segment is shortening. Unsaturated,
/// the closed loop is `ẍ = -D2 x + (β - 2ζ) D2 ẋ + G`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositiveFeedback {
    beta: f64,
}

impl PositiveFeedback {
    /// Feedback with gain `β`, which must be finite and `≥ 0`.
    pub fn new(beta: f64) -> Result<Self, ParamError> {
        check(
            beta.is_finite() && beta >= 0.0,
            Field::Beta,
            beta,
            "must be finite and >= 0",
        )?;
        Ok(PositiveFeedback { beta })
    }
    /// The gain `β`.
    pub fn beta(&self) -> f64 {
        self.beta
    }
}

impl Controller for PositiveFeedback {
    fn tensions(&self, model: &Model, _: f64, _: &[f64], v: &[f64], u: &mut [f64]) {
        for (uj, seg) in u.iter_mut().zip(model.segments()) {
            *uj = -self.beta * (v[seg.head] - v[seg.tail]);
        }
    }
    fn law(&self) -> ControlLaw {
        ControlLaw::StrainRateFeedback { beta: self.beta }
    }
    fn is_time_dependent(&self) -> bool {
        false
    }
}

/// Tensions prescribed as a function of time alone, `u = f(t)` (e.g. a travelling wave of
/// activation imposed from outside).
pub struct Prescribed<F> {
    f: F,
}

impl<F: Fn(f64, &mut [f64]) + Send + Sync> Prescribed<F> {
    /// Tensions given by `f(t, u)`, which writes every segment's command into `u`.
    pub fn new(f: F) -> Self {
        Prescribed { f }
    }
}

impl<F: Fn(f64, &mut [f64]) + Send + Sync> Controller for Prescribed<F> {
    fn tensions(&self, _: &Model, t: f64, _: &[f64], _: &[f64], u: &mut [f64]) {
        (self.f)(t, u);
    }
}

impl<F> std::fmt::Debug for Prescribed<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Prescribed(..)")
    }
}
