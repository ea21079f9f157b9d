//! Integrators: how a state is advanced in time (docs/model.md §4).
//!
//! * `api.rs` — the [`Integrator`] trait, [`System`] and [`Advance`] (it names no implementor);
//! * `scheme.rs` — the [`Scheme`]s by name;
//! * `fixed_step.rs` — [`FixedStep`], forward and semi-implicit Euler with the stick rule, on one
//!   body;
//! * `kernel.rs` — the one fixed step, generic over the lane type, that [`FixedStep`] runs on
//!   `f64` and the batch on eight lanes;
//! * `compact.rs` — the same step for a body whose nodes are the lanes of vector registers
//!   (up to 32 nodes in AVX-512 registers, up to 16 in AVX2 ones; `compact_none.rs` off x86-64);
//! * `long.rs` — the same step for a longer body (or one of another topology), its nodes
//!   vectorised eight consecutive nodes a register (AVX-512, or the portable arrays under
//!   run-time dispatch);
//! * `exact.rs` — [`Exact`], the event-driven closed-form solution.
//!
//! Here: [`Scheme::integrator`], which picks an implementor by scheme.

mod api;
#[cfg_attr(not(target_arch = "x86_64"), path = "compact_none.rs")]
pub(crate) mod compact;
mod exact;
mod fixed_step;
pub(crate) mod kernel;
mod long;
mod scheme;

pub use api::{Advance, Integrator, System};
pub(crate) use exact::DEFAULT_MAX_EVENTS;
pub use exact::{Exact, first_root};
pub use fixed_step::FixedStep;
pub use scheme::Scheme;

use crate::control::Controller;
use crate::error::ParamError;
use crate::model::Model;

impl Scheme {
    /// An integrator of this scheme for `model` under `controller`: a fixed step of `dt` for
    /// `euler` and `symplectic`, an event limit of `max_events` for `exact`, which refuses
    /// controllers that are not piecewise linear.
    pub fn integrator(
        self,
        model: &Model,
        controller: &dyn Controller,
        dt: f64,
        max_events: u64,
    ) -> Result<Box<dyn Integrator>, ParamError> {
        Ok(match self {
            Scheme::Euler | Scheme::Symplectic => Box::new(FixedStep::new(self, model, dt)?),
            Scheme::Exact => Box::new(Exact::with_max_events(model, controller, max_events)?),
        })
    }
}
