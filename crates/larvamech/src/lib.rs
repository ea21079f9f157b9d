//! # larvamech — the physics of a crawling Drosophila larva
//!
//! A one-dimensional ring of point masses joined by viscoelastic segments, asymmetric stick–slip
//! friction from the denticle bands, a head–tail link from the incompressible body fluid,
//! saturating muscle tensions and an energy ledger: the model of Ross, Lagogiannis & Webb,
//! *A model of larval biomechanics reveals exploitable passive properties for efficient
//! locomotion*. `docs/model.md` (in the repository) is the contract this crate implements; doc
//! comments cite its sections.
//!
//! The crate does no I/O. Its nouns are kept apart:
//!
//! * parameters — [`ModelParams`] (nondimensional, docs/model.md §2) and [`DimensionalParams`], plain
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
//! [`run`] ties them together; [`Simulation`] does the same step by step (and can own what it
//! runs); [`batch::run_batch`] runs many bodies at once, bit for bit as [`run`] would. A
//! [`Cancel`] token stops any of them from another thread. Errors: [`ParamError`] for bad
//! values, [`batch::BatchError`] for bodies that cannot share a batch, and [`Error`], which
//! either converts into.
//!
//! # Layout
//!
//! * `model/` — parameters, the validated [`Model`], [`State`], the friction table as a value,
//!   normal modes;
//! * `laws/` — each law of the model written once, generic over the lane type (segment force,
//!   friction table, stick rule, movement start, muscle clamp);
//! * `simd/` — the lane types the laws run on (`f64`, portable eight-lane arrays, AVX-512);
//! * `integrators/` — the [`Integrator`] trait (in a module that names no implementor), the
//!   fixed-step kernel, the compact one-body path, [`FixedStep`] and [`Exact`];
//! * `batch/` — many bodies in vector lanes;
//! * `run/` — settings, the driver ([`Simulation`], [`run`]), results and observers;
//! * `control.rs`, `ledger.rs`, `cancel.rs`, `error.rs` — controllers, the energy ledger and
//!   running counts, the cancel token, errors.
//!
//! ```
//! use larvamech::*;
//! let model = Model::new(ModelParams::default())?;            // Fig. 4A: N = 11, rigid link
//! let mut x = vec![0.0; 11];
//! x[10] = -2.0;                                               // head segment compressed
//! let initial = State::new(&model, x, vec![0.0; 11])?;
//! let result = run(&model, &Passive, initial, RunSettings::default(), &mut NoRecord)?;
//! assert!(result.movements() > 11);                           // the wave went round
//! # Ok::<(), ParamError>(())
//! ```

// The folders, each by concern (each module's doc says what lives there), in the order they
// depend on one another: nothing imports a module below it in this list.
pub mod batch;
mod cancel;
mod control;
mod error;
mod integrators;
mod laws;
mod ledger;
mod model;
mod run;
#[cfg(feature = "serde")]
pub mod serde_float;
mod simd;

pub use cancel::Cancel;
pub use control::{ControlLaw, Controller, Passive, PositiveFeedback, Prescribed};
pub use error::{Divergence, Error, Field, ParamError, Quantity};
pub use integrators::{Advance, Exact, FixedStep, Integrator, Scheme, System, first_root};
pub use ledger::{EnergyReport, Ledger, Tally};
pub use model::{
    BodyParams, DimensionalParams, Drive, Friction, FrictionForce, FrictionParams, MAX_NODES,
    Model, ModelParams, Nondimensional, NormalModes, Scales, Segment, State, Topology,
    normal_modes,
};
pub use run::{
    NoRecord, Observer, RunResult, RunSettings, Simulation, Termination, Trajectory, run,
    run_cancellable,
};

/// The version of this library.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
