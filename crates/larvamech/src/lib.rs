//! # larvamech — the physics of a crawling Drosophila larva
//!
//! A one-dimensional ring of point masses joined by viscoelastic segments, asymmetric stick–slip
//! friction from the denticle bands, a head–tail link from the incompressible body fluid,
//! saturating muscle tensions and an energy ledger: the model of Ross, Lagogiannis & Webb,
//! *A model of larval biomechanics reveals exploitable passive properties for efficient
//! locomotion*. `MODEL.md` (in the project's shared folder) is the contract this crate
//! implements; doc comments cite its sections.
//!
//! The crate does no I/O. Its nouns are kept apart:
//!
//! * parameters — [`ModelParams`] (nondimensional, MODEL.md §2) and [`DimensionalParams`], plain
//!   data, validated once by [`Model::new`] into a [`Model`];
//! * state — [`State`], checked against the model by [`State::new`];
//! * control — the [`Controller`] trait ([`Passive`], [`PositiveFeedback`], [`Prescribed`], or
//!   your own);
//! * integration — the [`Integrator`] trait, with [`Scheme::Euler`] and [`Scheme::Symplectic`]
//!   ([`FixedStep`]) and the exact event-driven [`Scheme::Exact`] ([`Exact`]); it advances to
//!   target times, so both kinds fit;
//! * observation — the [`Observer`] trait ([`Trajectory`], [`NoRecord`]) and the running
//!   [`Tally`] (energy [`Ledger`], movements, rest).
//!
//! [`run`] ties them together; [`Simulation`] does the same step by step; [`batch::run_batch`]
//! runs many bodies at once, bit for bit as [`run`] would.
//!
//! ```
//! use larvamech::*;
//! let model = Model::new(ModelParams::default())?;            // Fig. 4A: N = 11 ring
//! let mut x = vec![0.0; 11];
//! x[10] = -2.0;                                               // head segment compressed
//! let initial = State::new(&model, x, vec![0.0; 11])?;
//! let result = run(&model, &Passive, initial, RunSettings::default(), &mut NoRecord)?;
//! assert!(result.movements() > 11);                           // the wave went round
//! # Ok::<(), ParamError>(())
//! ```

pub mod batch;
mod cancel;
#[cfg_attr(not(target_arch = "x86_64"), path = "compact_none.rs")]
mod compact;
mod control;
mod error;
mod exact;
mod friction;
mod integrator;
mod kernel;
mod lanes;
mod ledger;
mod model;
mod modes;
mod params;
mod run;
#[cfg(feature = "serde")]
pub mod serde_float;
mod state;
#[cfg(target_arch = "x86_64")]
mod zmm;

pub use cancel::Cancel;
pub use control::{ControlLaw, Controller, Passive, PositiveFeedback, Prescribed};
pub use error::{Divergence, Field, ParamError, Quantity};
pub use exact::{Exact, first_root};
pub use friction::{Friction, FrictionForce};
pub use integrator::{Advance, FixedStep, Integrator, Scheme, System};
pub use ledger::{EnergyReport, Ledger, Tally};
pub use model::{MAX_NODES, Model, Segment};
pub use modes::{NormalModes, normal_modes};
pub use params::{
    BodyParams, DimensionalParams, Drive, FrictionParams, ModelParams, Nondimensional, Scales,
    Topology,
};
pub use run::{
    NoRecord, Observer, RunResult, RunSettings, Simulation, Termination, Trajectory, run,
    run_cancellable,
};
pub use state::State;

/// The version of this library.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
