//! The integration schemes, by name.

use std::fmt;
use std::str::FromStr;

/// The integration schemes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[non_exhaustive]
pub enum Scheme {
    /// Forward Euler, the paper's scheme: `x' = x + h ẋ`, `ẋ' = ẋ + h ẍ`.
    Euler,
    /// Semi-implicit (symplectic) Euler: `ẋ' = ẋ + h ẍ`, then `x' = x + h ẋ'`. The default: it
    /// keeps the energy ledger balanced where forward Euler gains energy.
    #[default]
    Symplectic,
    /// The exact event-driven solution of the piecewise-linear system ([`Exact`]): no time
    /// step; `dt` only sets the sample grid.
    Exact,
}

impl Scheme {
    /// All schemes.
    pub const ALL: [Scheme; 3] = [Scheme::Euler, Scheme::Symplectic, Scheme::Exact];
    /// The fixed-step schemes ([`FixedStep`]).
    pub const FIXED_STEP: [Scheme; 2] = [Scheme::Euler, Scheme::Symplectic];

    /// The lower-case name used in configs.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Euler => "euler",
            Scheme::Symplectic => "symplectic",
            Scheme::Exact => "exact",
        }
    }

    /// Whether this is a fixed-step scheme (`euler`, `symplectic`).
    pub fn is_fixed_step(self) -> bool {
        self != Scheme::Exact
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
            .ok_or_else(|| {
                format!("unknown scheme `{s}`: expected one of euler, symplectic, exact")
            })
    }
}
