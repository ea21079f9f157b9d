//! Errors of the physics library.
//!
//! A [`ParamError`] when a model, an initial state, a controller or run settings are built from
//! bad values — after which nothing can fail — and a [`Divergence`] when a run's state stops
//! being finite (reported in the run's result, not as an error). [`Error`] is the umbrella every
//! error of the crate converts into, for callers that want one type.

use std::fmt;

/// Which input a [`ParamError`] is about.
///
/// Each field has a stable dotted name (its [`Display`](fmt::Display)), the same as its key in a
/// `larvamech` config file where one exists, so that front ends can point at the offending value.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Field {
    /// `body.nodes`, the node count `N`.
    Nodes,
    /// `body.pinned`, or one entry of it.
    Pinned(Option<usize>),
    /// `friction.gamma`, the static friction against backward motion `γ`.
    Gamma,
    /// `friction.gamma_fb`, the forward/backward friction ratio `γ_fb`.
    GammaFb,
    /// `friction.gamma_ks`, the kinetic/static friction ratio `γ_ks`.
    GammaKs,
    /// `damping.zeta`, the damping ratio `ζ`.
    Zeta,
    /// `control.d`, the muscle tension limit `d`.
    MuscleLimit,
    /// `control.beta`, the positive-feedback gain `β`.
    Beta,
    /// A field of drive number `index` (`drive[index].nodes`, `.amplitude`, `.omega`, `.phase`).
    Drive {
        /// Position of the drive in the list of drives.
        index: usize,
        /// `nodes`, `amplitude`, `omega` or `phase`.
        field: &'static str,
    },
    /// `initial.x`, or one entry of it.
    InitialX(Option<usize>),
    /// `initial.v`, or one entry of it.
    InitialV(Option<usize>),
    /// `run.dt`, the time step.
    Dt,
    /// `run.t_end`, the duration of a run.
    TEnd,
    /// `run.record_every`, the recording stride in steps.
    RecordEvery,
    /// `run.scheme`, the integration scheme.
    Scheme,
    /// `run.max_events`, the event limit of the exact scheme.
    MaxEvents,
    /// A dimensional parameter (`dimensional.m`, `.k`, `.eta`, `.mu`, `.g`, `.b`, `.mu_fb`,
    /// `.mu_ks`, `.d`).
    Dimensional(&'static str),
    /// Anything else, named by the caller.
    Other(&'static str),
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let indexed = |f: &mut fmt::Formatter<'_>, name: &str, i: &Option<usize>| match i {
            Some(i) => write!(f, "{name}[{i}]"),
            None => f.write_str(name),
        };
        match self {
            Field::Nodes => f.write_str("body.nodes"),
            Field::Pinned(i) => indexed(f, "body.pinned", i),
            Field::Gamma => f.write_str("friction.gamma"),
            Field::GammaFb => f.write_str("friction.gamma_fb"),
            Field::GammaKs => f.write_str("friction.gamma_ks"),
            Field::Zeta => f.write_str("damping.zeta"),
            Field::MuscleLimit => f.write_str("control.d"),
            Field::Beta => f.write_str("control.beta"),
            Field::Drive { index, field } => write!(f, "drive[{index}].{field}"),
            Field::InitialX(i) => indexed(f, "initial.x", i),
            Field::InitialV(i) => indexed(f, "initial.v", i),
            Field::Dt => f.write_str("run.dt"),
            Field::TEnd => f.write_str("run.t_end"),
            Field::RecordEvery => f.write_str("run.record_every"),
            Field::Scheme => f.write_str("run.scheme"),
            Field::MaxEvents => f.write_str("run.max_events"),
            Field::Dimensional(name) => write!(f, "dimensional.{name}"),
            Field::Other(name) => f.write_str(name),
        }
    }
}

/// A value that a model, state, controller or run cannot be built from.
///
/// The message names the field, the value given and what is allowed, e.g.
/// `friction.gamma_fb = 0 is not allowed: must be > 0`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value} is not allowed: {allowed}")]
pub struct ParamError {
    /// The offending input.
    pub field: Field,
    /// The value given, as text.
    pub value: String,
    /// What would have been accepted.
    pub allowed: String,
}

impl ParamError {
    /// A new error for `field`, whose `value` is not `allowed`.
    pub fn new(field: Field, value: impl fmt::Display, allowed: impl Into<String>) -> Self {
        let text = value.to_string();
        // Rust writes tiny and huge floats out in full (1e-320 as 320 digits); use exponent form.
        let value = match text.parse::<f64>() {
            Ok(v) if text.len() > 20 && v.is_finite() => format!("{v:e}"),
            _ => text,
        };
        ParamError {
            field,
            value,
            allowed: allowed.into(),
        }
    }
}

/// Which part of the state became non-finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum Quantity {
    /// A displacement `x_i`.
    Position,
    /// A velocity `ẋ_i`.
    Velocity,
}

/// The state of a run stopped being finite (for example positive feedback with `d = ∞` and a
/// gain high enough for the amplitude to grow without bound until it overflows).
///
/// The state kept by the run is the last finite one; `t` is the time of the first state that is
/// not finite (one step later on the fixed-step schemes).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[error(
    "the run diverged at t = {t}: {quantity} of node {node} became {value} \
     (the last finite state is kept; a smaller time step, a lower gain or a finite muscle limit may help)"
)]
pub struct Divergence {
    /// Time of the first state that is not finite.
    pub t: f64,
    /// The first node whose state became non-finite.
    pub node: usize,
    /// Position or velocity.
    pub quantity: Quantity,
    /// The non-finite value.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub value: f64,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::Position => "the position",
            Quantity::Velocity => "the velocity",
        })
    }
}

/// Shorthand used by every validating constructor.
pub(crate) fn check(
    ok: bool,
    field: Field,
    value: impl fmt::Display,
    allowed: &str,
) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError::new(field, value, allowed))
    }
}

/// Any error of this crate, for callers that want one type (`?` converts into it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A value that a model, state, controller or run cannot be built from.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Bodies that cannot be run as one batch.
    #[error(transparent)]
    Batch(#[from] crate::batch::BatchError),
}
