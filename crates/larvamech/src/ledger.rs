//! The energy ledger (docs/model.md §3) and the other running counts of a run: movements (docs/model.md §5)
//! and rest.

use crate::model::{Model, State};

/// Energy that has left or entered the body since the start of a run (docs/model.md §3).
///
/// Losses are counted positive: `viscous = ∫ 2ζ ẋᵀ D2 ẋ dt`, `friction = ∫ -Gᵀ ẋ dt`; inputs are
/// counted positive: `muscle_work = ∫ (B u)ᵀ ẋ dt`, `drive_work = ∫ f_driveᵀ ẋ dt`. The balance
/// `K + U + viscous + friction - muscle_work - drive_work = K0 + U0` then holds up to the error of
/// the integrator.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Ledger {
    /// `K0 + U0`, the energy at the start.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub initial: f64,
    /// Energy dissipated by the segments' dampers.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub viscous: f64,
    /// Energy dissipated by friction, including the stiction impulse that stops a node.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub friction: f64,
    /// Work done by the muscles.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub muscle_work: f64,
    /// Work done by the external drives.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub drive_work: f64,
}

/// The ledger closed at one state: every term, and how well they balance.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct EnergyReport {
    /// Kinetic energy `K` now.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub kinetic: f64,
    /// Elastic energy `U` now.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub elastic: f64,
    /// Viscous loss so far.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub viscous: f64,
    /// Friction loss so far.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub friction: f64,
    /// Muscle work so far.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub muscle_work: f64,
    /// Drive work so far.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub drive_work: f64,
    /// `K0 + U0`.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub initial: f64,
    /// `K + U + viscous + friction - muscle_work - drive_work - (K0 + U0)`.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub residual: f64,
    /// `|residual|` relative to all the energy that was ever available,
    /// `K0 + U0 + |muscle_work| + |drive_work|` (0 when that is 0).
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub balance_error: f64,
}

impl Ledger {
    /// A ledger opened at `state`.
    pub fn open(model: &Model, state: &State) -> Ledger {
        Ledger {
            initial: model.kinetic_energy(&state.v) + model.elastic_energy(&state.x),
            ..Ledger::default()
        }
    }

    /// Closes the ledger at `state`.
    pub fn report(&self, model: &Model, state: &State) -> EnergyReport {
        let kinetic = model.kinetic_energy(&state.v);
        let elastic = model.elastic_energy(&state.x);
        let residual = kinetic + elastic + self.viscous + self.friction
            - self.muscle_work
            - self.drive_work
            - self.initial;
        let scale = self.initial + self.muscle_work.abs() + self.drive_work.abs();
        EnergyReport {
            kinetic,
            elastic,
            viscous: self.viscous,
            friction: self.friction,
            muscle_work: self.muscle_work,
            drive_work: self.drive_work,
            initial: self.initial,
            residual,
            balance_error: if scale > 0.0 {
                residual.abs() / scale
            } else {
                residual.abs()
            },
        }
    }
}

/// The running counts of a run that integrators update as they go.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Tally {
    /// The energy ledger.
    pub ledger: Ledger,
    /// Sliding episodes started by each node (docs/model.md §5).
    pub movements: Vec<u64>,
    /// Fixed steps taken (or, for an event-driven integrator, closed-form segments solved).
    pub steps: u64,
    /// Events located (event-driven integrators only).
    pub events: u64,
    /// Since when the body has been at rest without interruption, if it is at rest now.
    pub rest_since: Option<f64>,
}

impl Tally {
    /// Opens the counts at the initial state: a node set moving at `t = 0` starts a movement
    /// there (docs/model.md §5).
    pub fn open(model: &Model, state: &State) -> Tally {
        Tally {
            ledger: Ledger::open(model, state),
            movements: state.v.iter().map(|&v| u64::from(v != 0.0)).collect(),
            steps: 0,
            events: 0,
            rest_since: None,
        }
    }

    /// Records whether the body is at rest at time `t`.
    pub fn note_rest(&mut self, t: f64, at_rest: bool) {
        if !at_rest {
            self.rest_since = None;
        } else if self.rest_since.is_none() {
            self.rest_since = Some(t);
        }
    }
}
