//! What every integrator is: the [`Integrator`] trait, the problem it is given ([`System`]) and
//! why it returns ([`Advance`]). This module names no implementor.
//!
//! An [`Integrator`] advances a [`State`] it does not own towards a target time, updating the
//! run's [`Tally`] (ledger, movements, rest) as it goes, and says why it stopped ([`Advance`]).
//! The fixed-step schemes take steps of `dt` and land on targets that are whole multiples of it;
//! an event-driven integrator advances from event to event and lands on any target time, so
//! the trait speaks of target times, not of steps.

use super::scheme::Scheme;
use crate::cancel::Cancel;
use crate::control::Controller;
use crate::error::Divergence;
use crate::ledger::Tally;
use crate::model::{Model, State};

/// The problem an integrator solves: a model and the controller acting on it, and the token
/// that may ask it to stop.
#[derive(Clone, Copy)]
pub struct System<'a> {
    /// The body.
    pub model: &'a Model,
    /// Its muscles' controller.
    pub controller: &'a dyn Controller,
    /// Polled while advancing, if given ([`Cancel`]).
    pub cancel: Option<&'a Cancel>,
}

impl System<'_> {
    /// Whether the run has been asked to stop.
    #[inline]
    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(Cancel::is_cancelled)
    }
}

/// Why [`Integrator::advance`] returned.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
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
    /// The [`System`]'s cancel token was set; the state is the last one reached.
    Cancelled,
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
