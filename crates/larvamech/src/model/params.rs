//! Plain-data parameters of a body (docs/model.md §1–2), in nondimensional and dimensional form.
//!
//! These structs hold unchecked values; [`Model::new`](crate::Model::new) validates them once.
//! Every default is the one of docs/model.md §6 (the paper's Fig. 4A case).

use crate::error::{Field, ParamError, check};
use std::fmt;
use std::str::FromStr;

/// How the head `N-1` and the tail `0` are coupled (docs/model.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[non_exhaustive]
pub enum Topology {
    /// `N` segments: the `N-1` body segments and a spring-damper from head to tail (the paper's
    /// circulant Eq. 3 read alone).
    Ring,
    /// `N-1` body segments and the constraint `ẋ_0 = ẋ_{N-1}`, enforced exactly: head and tail
    /// move as one body of mass 2 (the paper's text; the default, docs/model.md §1).
    #[default]
    Rigid,
    /// `N-1` body segments and no link between head and tail.
    Open,
    /// As [`Topology::Ring`] (`N` segments, the head–tail spring-damper), but the link segment
    /// `N-1` has no muscle: its tension is `0` after the clamp whatever the controller commands,
    /// so the link is a passive spring-damper. Written `ring-passive-link`.
    #[cfg_attr(feature = "serde", serde(rename = "ring-passive-link"))]
    RingPassiveLink,
}

impl Topology {
    /// All topologies, in the order of docs/model.md §1.
    pub const ALL: [Topology; 4] = [
        Topology::Ring,
        Topology::Rigid,
        Topology::Open,
        Topology::RingPassiveLink,
    ];

    /// The lower-case name used in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Topology::Ring => "ring",
            Topology::Rigid => "rigid",
            Topology::Open => "open",
            Topology::RingPassiveLink => "ring-passive-link",
        }
    }

    /// Number of segments of a body of `nodes` nodes.
    pub fn segment_count(self, nodes: usize) -> usize {
        match self {
            Topology::Ring | Topology::RingPassiveLink => nodes,
            Topology::Rigid | Topology::Open => nodes.saturating_sub(1),
        }
    }

    /// Whether the head–tail link is a spring-damper segment (`ring`, `ring-passive-link`).
    pub fn has_link_segment(self) -> bool {
        matches!(self, Topology::Ring | Topology::RingPassiveLink)
    }

    /// Whether segment `j` of a body of `nodes` nodes has a muscle: every segment but the
    /// `ring-passive-link` link `N-1`.
    pub fn has_muscle(self, j: usize, nodes: usize) -> bool {
        !(self == Topology::RingPassiveLink && j + 1 == nodes)
    }

    /// The fewest nodes this topology makes sense with: a ring or a rigid link needs three
    /// (with two, the head–tail link would join the two ends of the only segment), an open chain
    /// needs one segment.
    pub fn min_nodes(self) -> usize {
        match self {
            Topology::Ring | Topology::RingPassiveLink | Topology::Rigid => 3,
            Topology::Open => 2,
        }
    }
}

impl fmt::Display for Topology {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Topology {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Topology::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown topology `{s}`: expected one of ring, rigid, open, ring-passive-link"
                )
            })
    }
}

/// The shape of the body.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct BodyParams {
    /// Node count `N` (head, tail and the segment boundaries). Default 11.
    pub nodes: usize,
    /// Head–tail coupling. Default [`Topology::Rigid`], the paper's text (docs/model.md §1).
    pub topology: Topology,
    /// Indices of nodes held at rest (`ẍ_i = ẋ_i = 0`). Default none.
    pub pinned: Vec<usize>,
}

impl Default for BodyParams {
    fn default() -> Self {
        BodyParams {
            nodes: 11,
            topology: Topology::default(),
            pinned: Vec::new(),
        }
    }
}

/// Asymmetric Coulomb friction with stiction (paper Eq. 5, docs/model.md §2).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct FrictionParams {
    /// `γ ≥ 0`: maximum static friction against backward motion; `0` turns friction off.
    /// Default 0.9.
    pub gamma: f64,
    /// `γ_fb > 0`: forward/backward ratio (forward static limit `γ_fb γ`). Default 0.9.
    pub gamma_fb: f64,
    /// `γ_ks ∈ [0, 1]`: kinetic/static ratio. Default 0.1.
    pub gamma_ks: f64,
}

impl Default for FrictionParams {
    fn default() -> Self {
        FrictionParams {
            gamma: 0.9,
            gamma_fb: 0.9,
            gamma_ks: 0.1,
        }
    }
}

impl FrictionParams {
    /// No friction at all (`γ = 0`).
    pub fn none() -> Self {
        FrictionParams {
            gamma: 0.0,
            ..Self::default()
        }
    }

    /// Checks the ranges of docs/model.md §2.
    pub fn validate(&self) -> Result<(), ParamError> {
        let FrictionParams {
            gamma,
            gamma_fb,
            gamma_ks,
        } = *self;
        check(
            gamma.is_finite() && gamma >= 0.0,
            Field::Gamma,
            gamma,
            "must be finite and >= 0",
        )?;
        check(
            gamma_fb.is_finite() && gamma_fb > 0.0,
            Field::GammaFb,
            gamma_fb,
            "must be finite and > 0",
        )?;
        check(
            (0.0..=1.0).contains(&gamma_ks),
            Field::GammaKs,
            gamma_ks,
            "must lie in [0, 1]",
        )
    }
}

/// An external force `F cos(ω t + φ)` applied to each of a set of nodes (the paper's Fig. 5
/// drives the tail).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Drive {
    /// The nodes the force acts on (each receives the full force).
    pub nodes: Vec<usize>,
    /// `F`, in units of the force unit `b`.
    pub amplitude: f64,
    /// `ω`, in units of `1 / t_c`; may be 0 for a constant force `F cos φ`.
    pub omega: f64,
    /// `φ`, in radians. Default 0 (when read with serde).
    #[cfg_attr(feature = "serde", serde(default))]
    pub phase: f64,
}

impl Drive {
    /// The force at time `t`, `F cos(ωt + φ)`, with the rounding of `ωt` corrected for (so
    /// that it stays exact late in a long run; docs/model.md §2). The fixed-step schemes give
    /// this value every 256 steps and turn it by `ωh` in between (docs/model.md §4).
    #[inline]
    pub fn force(&self, t: f64) -> f64 {
        crate::laws::drive::Phasor::anchor(&self.into(), t).cos
    }
}

/// Everything that defines a body and its environment, nondimensional (docs/model.md §2).
///
/// Build a validated [`Model`](crate::Model) from it with [`Model::new`](crate::Model::new).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct ModelParams {
    /// Node count, topology and pinned nodes.
    pub body: BodyParams,
    /// Friction of the denticle bands.
    pub friction: FrictionParams,
    /// Damping ratio `ζ ≥ 0`. Default 0.
    pub zeta: f64,
    /// Muscle tension limit `d ≥ 0`; tensions are clamped into `[0, d]`. `f64::INFINITY`
    /// (the default) means no saturation.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub muscle_limit: f64,
    /// External sinusoidal drives. Default none.
    pub drives: Vec<Drive>,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            body: BodyParams::default(),
            friction: FrictionParams::default(),
            zeta: 0.0,
            muscle_limit: f64::INFINITY,
            drives: Vec::new(),
        }
    }
}

/// The model in physical units (paper Eq. 1–2). Any consistent unit system will do.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DimensionalParams {
    /// Mass of one node `m > 0`.
    pub m: f64,
    /// Spring constant of one segment `k > 0`.
    pub k: f64,
    /// Damping constant of one segment `η ≥ 0`.
    pub eta: f64,
    /// Static friction coefficient of the denticle bands `μ ≥ 0`.
    pub mu: f64,
    /// Gravitational acceleration `g > 0`.
    pub g: f64,
    /// Muscle gain `b > 0` (the force unit of the nondimensional model).
    pub b: f64,
    /// Forward/backward friction ratio `μ_fb > 0`.
    pub mu_fb: f64,
    /// Kinetic/static friction ratio `μ_ks ∈ [0, 1]`.
    pub mu_ks: f64,
    /// Largest muscle force `d_dim ≥ 0` (a force; may be infinite, which is what an omitted
    /// `d` reads as with serde).
    #[cfg_attr(
        feature = "serde",
        serde(with = "crate::serde_float", default = "crate::serde_float::infinity")
    )]
    pub d: f64,
}

/// The nondimensional numbers that [`DimensionalParams`] reduce to (docs/model.md §2).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Nondimensional {
    /// `ζ = η / (2 √(k m))`.
    pub zeta: f64,
    /// `γ = μ m g / b`, `γ_fb = μ_fb`, `γ_ks = μ_ks`.
    pub friction: FrictionParams,
    /// `d = d_dim / b`.
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub muscle_limit: f64,
}

/// The units that turn nondimensional quantities back into physical ones: time `t_c = √(m/k)`,
/// length `b/k`, force `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Scales {
    /// Node mass `m`.
    pub m: f64,
    /// Segment stiffness `k`.
    pub k: f64,
    /// Force unit `b`.
    pub b: f64,
    /// Gravitational acceleration `g` (needed to turn `γ` into `μ`).
    pub g: f64,
}

impl Scales {
    /// Time unit `t_c = √(m/k)`.
    pub fn time(&self) -> f64 {
        (self.m / self.k).sqrt()
    }
    /// Length unit `b / k`.
    pub fn length(&self) -> f64 {
        self.b / self.k
    }
    /// Velocity unit `(b/k) / t_c`.
    pub fn velocity(&self) -> f64 {
        self.length() / self.time()
    }
    /// Force unit `b`.
    pub fn force(&self) -> f64 {
        self.b
    }
    /// Energy unit `b² / k` (force × length).
    pub fn energy(&self) -> f64 {
        self.b * self.b / self.k
    }
    /// Angular-frequency unit `1 / t_c`.
    pub fn angular_frequency(&self) -> f64 {
        1.0 / self.time()
    }
    /// The dimensional feedback gain `β_dim` (muscle force per unit shortening speed) of a
    /// nondimensional gain `β`: `β_dim = β b / v_unit`.
    pub fn feedback_gain(&self, beta: f64) -> f64 {
        beta * self.force() / self.velocity()
    }

    fn validate(&self) -> Result<(), ParamError> {
        for (name, value) in [("m", self.m), ("k", self.k), ("b", self.b), ("g", self.g)] {
            check(
                value.is_finite() && value > 0.0,
                Field::Dimensional(name),
                value,
                "must be finite and > 0",
            )?;
        }
        Ok(())
    }
}

impl DimensionalParams {
    /// The scales `m, k, b, g` of this parameter set.
    pub fn scales(&self) -> Scales {
        Scales {
            m: self.m,
            k: self.k,
            b: self.b,
            g: self.g,
        }
    }

    /// Reduces to the nondimensional numbers of docs/model.md §2, checking every value.
    pub fn to_nondimensional(&self) -> Result<Nondimensional, ParamError> {
        self.scales().validate()?;
        let d = |name, value: f64, ok: bool, allowed: &str| {
            check(ok, Field::Dimensional(name), value, allowed)
        };
        d(
            "eta",
            self.eta,
            self.eta.is_finite() && self.eta >= 0.0,
            "must be finite and >= 0",
        )?;
        d(
            "mu",
            self.mu,
            self.mu.is_finite() && self.mu >= 0.0,
            "must be finite and >= 0",
        )?;
        d(
            "mu_fb",
            self.mu_fb,
            self.mu_fb.is_finite() && self.mu_fb > 0.0,
            "must be finite and > 0",
        )?;
        d(
            "mu_ks",
            self.mu_ks,
            (0.0..=1.0).contains(&self.mu_ks),
            "must lie in [0, 1]",
        )?;
        d(
            "d",
            self.d,
            self.d >= 0.0,
            "must be >= 0 (infinity allowed)",
        )?;
        Ok(Nondimensional {
            zeta: self.eta / (2.0 * (self.k * self.m).sqrt()),
            friction: FrictionParams {
                gamma: self.mu * self.m * self.g / self.b,
                gamma_fb: self.mu_fb,
                gamma_ks: self.mu_ks,
            },
            muscle_limit: self.d / self.b,
        })
    }

    /// The dimensional parameters that reduce to `nd` under the given `scales` (the inverse of
    /// [`to_nondimensional`](Self::to_nondimensional)).
    pub fn from_nondimensional(nd: &Nondimensional, scales: Scales) -> Result<Self, ParamError> {
        scales.validate()?;
        nd.friction.validate()?;
        check(
            nd.zeta.is_finite() && nd.zeta >= 0.0,
            Field::Zeta,
            nd.zeta,
            "must be finite and >= 0",
        )?;
        check(
            nd.muscle_limit >= 0.0,
            Field::MuscleLimit,
            nd.muscle_limit,
            "must be >= 0 (infinity allowed)",
        )?;
        let Scales { m, k, b, g } = scales;
        Ok(DimensionalParams {
            m,
            k,
            eta: 2.0 * nd.zeta * (k * m).sqrt(),
            mu: nd.friction.gamma * b / (m * g),
            g,
            b,
            mu_fb: nd.friction.gamma_fb,
            mu_ks: nd.friction.gamma_ks,
            d: nd.muscle_limit * b,
        })
    }
}
