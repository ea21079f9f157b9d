//! Muscle controllers: what tension each segment's muscle develops (docs/model.md §2).
//!
//! A controller returns *raw* commands; the model clamps them into `[0, d]` before they act, so
//! the saturation of docs/model.md §2 holds for every controller, including user-written ones.
//!
//! # Controllers with memory
//!
//! A controller is shared (`&self`, `Sync`): what it remembers — the phases of an oscillator
//! network, the past strain rates of a delayed reflex, the hidden state of a learned policy — is
//! not kept in it but in the run's [`State::memory`](crate::State::memory), a vector of
//! [`Controller::memory_len`] numbers that travels with the body's state (so that one controller
//! can drive many bodies, each with its own memory, and a result carries the memory it ended
//! with). The contract, for the fixed-step schemes:
//!
//! 1. A run starts from [`Controller::initial_memory`] (unless its initial state brings a memory
//!    of its own).
//! 2. Each step calls [`Controller::tensions`] once at the step's start, with the body's state and
//!    the memory at that time; it may be called again at the same state (to record a sample, or
//!    to test for rest) and must then give the same commands. It never changes the memory.
//! 3. When the step is taken, the integrator calls [`Controller::advance`] exactly once, with the
//!    state at the step's start and the step `dt`, to bring the memory to the step's end. A step
//!    that is not taken (the run stopped at rest, diverged or was cancelled) does not advance it;
//!    recording and sampling never do.
//!
//! A controller with memory reports [`ControlLaw::General`]; the exact scheme refuses such
//! controllers (it needs a piecewise-linear law), and the batched engine runs their bodies on
//! the one-body path.

use crate::error::{Field, ParamError, check};
use crate::model::Model;

/// What an integrator may know about a controller's law. The fixed-step integrators only call
/// [`Controller::tensions`]; the exact integrator needs the law to be piecewise linear.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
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

/// A muscle controller (module docs: the contract for controllers with memory).
pub trait Controller: Send + Sync {
    /// Writes the raw tension command of every segment into `u` (length = segment count) at time
    /// `t`, state `(x, v)` and controller memory `memory` (empty for a memoryless controller).
    /// Called once per step at the start of the step (and once per recorded sample), so it must
    /// not depend on how often it is called.
    fn tensions(&self, model: &Model, t: f64, x: &[f64], v: &[f64], memory: &[f64], u: &mut [f64]);

    /// How many numbers this controller remembers between steps for `model` (0, the default:
    /// memoryless).
    fn memory_len(&self, model: &Model) -> usize {
        let _ = model;
        0
    }

    /// Writes the memory a run starts from (called once, before the first step, when the
    /// initial state has no memory of its own). The default leaves zeros.
    fn initial_memory(&self, model: &Model, memory: &mut [f64]) {
        let _ = (model, memory);
    }

    /// Advances `memory` over one step of length `dt` that starts at time `t` in state `(x, v)`
    /// (module docs: called exactly once per step taken). The default does nothing.
    fn advance(&self, model: &Model, t: f64, dt: f64, x: &[f64], v: &[f64], memory: &mut [f64]) {
        let _ = (model, t, dt, x, v, memory);
    }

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
    fn tensions(&self, _: &Model, _: f64, _: &[f64], _: &[f64], _: &[f64], u: &mut [f64]) {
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
    fn tensions(&self, model: &Model, _: f64, _: &[f64], v: &[f64], _: &[f64], u: &mut [f64]) {
        for (uj, seg) in u.iter_mut().zip(model.segments()) {
            *uj = crate::laws::feedback_command(-self.beta, v[seg.head] - v[seg.tail]);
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
    fn tensions(&self, _: &Model, t: f64, _: &[f64], _: &[f64], _: &[f64], u: &mut [f64]) {
        (self.f)(t, u);
    }
}

impl<F> std::fmt::Debug for Prescribed<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Prescribed(..)")
    }
}
