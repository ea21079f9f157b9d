//! The compact one-body path needs x86-64 registers, AVX-512 or AVX2 (`src/compact.rs`);
//! elsewhere there is none, and every body takes the generic kernel.

use super::kernel::{Coefficients, Rows, Shape};
use crate::ledger::Tally;

/// Never built on this architecture.
#[derive(Debug, Clone)]
pub(crate) enum Compact {}

/// Why a compact run returned (never, here).
pub(crate) enum Ended {
    Reached,
    AtRest,
    Diverged(crate::Divergence),
}

/// No body takes the AVX2 registers here.
#[cfg(test)]
pub(crate) const MAX_NODES_AVX2: usize = 0;

impl Compact {
    pub fn new(_: &Shape) -> Option<Compact> {
        None
    }
    #[cfg(test)]
    pub fn registers(&self) -> &'static str {
        match *self {}
    }
    #[allow(clippy::too_many_arguments)]
    pub fn run<const EULER: bool, const MUSCLES: u8>(
        &self,
        _: &Coefficients<f64>,
        _: &mut Rows<f64>,
        _: f64,
        _: &mut u64,
        _: u64,
        _: bool,
        _: &mut Tally,
        _: &mut crate::laws::drive::Clock,
    ) -> Ended {
        match *self {}
    }
}
