//! The lane types the laws and the fixed step run on, and what each supplies.
//!
//! * `f64` — one body, one value;
//! * [`F8`] (`f8.rs`) — eight bodies in portable arrays, compiled under `pulp`'s run-time
//!   dispatch for AVX-512, AVX2 or SSE2;
//! * `Z8` (`zmm.rs`, x86-64) — eight bodies in one AVX-512 register, with `k`-register masks
//!   and one-instruction masked compares.
//!
//! * `Y8` (`ymm.rs`, x86-64) — eight lanes in two AVX2 registers, masks as their bit patterns
//!   (the batch and the long-body path where there is no AVX-512);
//! * `Y4` (`ymm.rs`, x86-64) — four lanes in one AVX2 register.
//!
//! (The compact one-body path, `integrators/compact.rs`, adds one more: one to four AVX-512 or
//! AVX2 registers whose lanes are the nodes of one body.)
//!
//! A lane type is primitive operations only: IEEE arithmetic lane by lane (no fused
//! multiply–add, so that every type gives the same bits), compares that follow Rust's (with a
//! NaN, `==`, `<`, `>`, `>=` are false and `!=` is true), selects, and masked compares. The laws
//! that decide with them are in `crate::laws`, once.

mod f8;
#[cfg(target_arch = "x86_64")]
pub(crate) mod ymm;
#[cfg(target_arch = "x86_64")]
pub(crate) mod zmm;

#[cfg(test)]
pub(crate) use f8::N;
pub(crate) use f8::{Eight, F8};

use std::ops::{Add, BitAnd, BitOr, BitXor, Mul, Neg, Not, Sub};

/// A number type the laws and the fixed step can run on (module docs).
pub(crate) trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// One flag per lane.
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + BitXor<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// What it takes to make a value (a CPU-feature token for intrinsics; nothing otherwise).
    type Ctx: Copy;
    /// The context this value was made with.
    fn ctx(self) -> Self::Ctx;
    /// Every lane `v`.
    fn splat(ctx: Self::Ctx, v: f64) -> Self;
    /// Every flag `b`.
    fn flag(ctx: Self::Ctx, b: bool) -> Self::Mask;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self == o`.
    fn eq(self, o: Self) -> Self::Mask;
    /// `self != o` (true with a NaN).
    fn ne(self, o: Self) -> Self::Mask;
    /// `self >= o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// `t` where `m` is set, else `f`.
    fn select(m: Self::Mask, t: Self, f: Self) -> Self;
    /// `t` where `m` is set, else `+0`. Its own operation because a register type whose masks
    /// are full bit patterns does it in one `and`: given a select against zero, LLVM makes the
    /// `and` itself but first rebuilds the mask from its sign bits (one more instruction), not
    /// knowing that a compare's lanes are all ones or all zeros.
    #[inline(always)]
    fn keep(m: Self::Mask, t: Self) -> Self {
        Self::select(m, t, Self::splat(t.ctx(), 0.0))
    }
    /// `+0` where `m` is set, else `f` ([`Lane::keep`] of the other lanes; one `andnot`).
    #[inline(always)]
    fn clear(m: Self::Mask, f: Self) -> Self {
        Self::select(m, Self::splat(f.ctx(), 0.0), f)
    }

    /// `m & (self > o)`.
    #[inline(always)]
    fn and_gt(self, m: Self::Mask, o: Self) -> Self::Mask {
        m & self.gt(o)
    }
    /// `m & (self < o)`.
    #[inline(always)]
    fn and_lt(self, m: Self::Mask, o: Self) -> Self::Mask {
        m & self.lt(o)
    }
    /// `m & (self >= o)`.
    #[inline(always)]
    fn and_ge(self, m: Self::Mask, o: Self) -> Self::Mask {
        m & self.ge(o)
    }
    /// `m & (self != o)`.
    #[inline(always)]
    fn and_ne(self, m: Self::Mask, o: Self) -> Self::Mask {
        m & self.ne(o)
    }
    /// `m & !(self > o)` (true with a NaN).
    #[inline(always)]
    fn and_not_gt(self, m: Self::Mask, o: Self) -> Self::Mask {
        m & !self.gt(o)
    }
    /// `m | then()`: for one lane `then` is evaluated only if `m` is not set, so that the laws
    /// become branches the predictor gets right (a node keeps sliding or stays stuck for many
    /// steps); for many lanes both are.
    #[inline(always)]
    fn or_else(m: Self::Mask, then: impl FnOnce() -> Self::Mask) -> Self::Mask {
        m | then()
    }
}

// One body: plain comparisons; `select` is an `if`, which the compiler turns into a branch or a
// conditional move as it sees fit.
impl Lane for f64 {
    type Mask = bool;
    type Ctx = ();
    #[inline(always)]
    fn ctx(self) {}
    #[inline(always)]
    fn splat(_: (), v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn flag(_: (), b: bool) -> bool {
        b
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn ne(self, o: Self) -> bool {
        self != o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn select(m: bool, t: Self, f: Self) -> Self {
        if m { t } else { f }
    }
    // Short-circuiting: the compare is skipped when the mask says it cannot matter.
    #[inline(always)]
    fn and_gt(self, m: bool, o: Self) -> bool {
        m && self > o
    }
    #[inline(always)]
    fn and_lt(self, m: bool, o: Self) -> bool {
        m && self < o
    }
    #[inline(always)]
    fn and_ge(self, m: bool, o: Self) -> bool {
        m && self >= o
    }
    #[inline(always)]
    fn and_ne(self, m: bool, o: Self) -> bool {
        m && self != o
    }
    // "Not greater" on purpose: true with a NaN (the stick rule stops a NaN).
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    #[inline(always)]
    fn and_not_gt(self, m: bool, o: Self) -> bool {
        m && !(self > o)
    }
    #[inline(always)]
    fn or_else(m: bool, then: impl FnOnce() -> bool) -> bool {
        m || then()
    }
}
