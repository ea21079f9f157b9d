//! Eight `f64` lanes and their masks as plain arrays ([`F8`], [`M8`]), for the batched engine,
//! and what the batch needs of an eight-lane type ([`Eight`]).
//!
//! Every operation is a lane-wise loop over a fixed-size array, marked `#[inline(always)]`, so
//! that it compiles to whatever vector instructions the enclosing function is built for: the
//! batched step runs inside `pulp`'s run-time dispatch, which builds it for AVX-512 on this
//! machine (one `zmm` instruction per operation and `k`-register masks), AVX2 elsewhere, SSE2
//! at worst. Each lane does exactly the IEEE operation the one-body path does (no fused
//! multiply–add), so results stay bit-identical to it. Comparisons follow Rust's: with a NaN,
//! `==`, `<`, `>` are false and `!=` is true.

use super::Lane;
use std::ops::{
    Add, AddAssign, BitAnd, BitAndAssign, BitOr, BitXor, Mul, Neg, Not, Sub, SubAssign,
};

/// Number of lanes.
pub(crate) const N: usize = 8;

/// What the batched engine needs of an eight-lane type beyond the step's arithmetic: lane
/// access, a few tests, and a way to run code compiled for the instructions it uses.
pub(crate) trait Eight: Lane {
    /// The context, if this CPU can run this lane type.
    fn available() -> Option<Self::Ctx>;
    /// The lanes as an array, and back.
    fn from_array(ctx: Self::Ctx, lanes: [f64; N]) -> Self;
    fn to_array(self) -> [f64; N];
    /// Lanes that are NaN.
    fn is_nan(self) -> Self::Mask;
    /// Lanes that are infinite or NaN.
    fn non_finite(self) -> Self::Mask;
    /// Whether any flag is set; flag `l`; set flag `l`.
    fn any(m: Self::Mask) -> bool;
    fn get(m: Self::Mask, l: usize) -> bool;
    fn set(m: &mut Self::Mask, l: usize, flag: bool);
    /// Runs `f` compiled for this lane type's instructions (everything `f` calls must be
    /// `#[inline(always)]` to be compiled so).
    fn vectorize<R>(ctx: Self::Ctx, f: impl FnOnce() -> R) -> R;
}

impl Eight for F8 {
    fn available() -> Option<()> {
        Some(())
    }
    #[inline(always)]
    fn from_array(_: (), lanes: [f64; N]) -> F8 {
        F8(lanes)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; N] {
        self.0
    }
    #[inline(always)]
    fn is_nan(self) -> M8 {
        F8::is_nan(self)
    }
    #[inline(always)]
    fn non_finite(self) -> M8 {
        !self.is_finite()
    }
    #[inline(always)]
    fn any(m: M8) -> bool {
        m.any()
    }
    #[inline(always)]
    fn get(m: M8, l: usize) -> bool {
        m.get(l)
    }
    #[inline(always)]
    fn set(m: &mut M8, l: usize, flag: bool) {
        M8::set(m, l, flag);
    }
    /// Under `pulp`'s run-time dispatch: AVX-512, AVX2 or SSE2, whichever the CPU has.
    #[inline(always)]
    fn vectorize<R>(_: (), f: impl FnOnce() -> R) -> R {
        pulp::Arch::new().dispatch(f)
    }
}

/// Eight `f64` lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct F8(pub [f64; N]);

/// Eight lane flags, each all ones or all zeros (the layout of a vector compare's result), so
/// that mask logic and selects are plain bitwise vector operations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(64))]
pub(crate) struct M8(pub [u64; N]);

impl F8 {
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        F8([v; N])
    }
    #[inline(always)]
    fn compare(self, other: F8, op: impl Fn(f64, f64) -> bool) -> M8 {
        let mut m = [0u64; N];
        for l in 0..N {
            m[l] = 0u64.wrapping_sub(u64::from(op(self.0[l], other.0[l])));
        }
        M8(m)
    }
    #[inline(always)]
    pub fn simd_eq(self, other: F8) -> M8 {
        self.compare(other, |a, b| a == b)
    }
    #[inline(always)]
    pub fn simd_ne(self, other: F8) -> M8 {
        self.compare(other, |a, b| a != b)
    }
    #[inline(always)]
    pub fn simd_gt(self, other: F8) -> M8 {
        self.compare(other, |a, b| a > b)
    }
    #[inline(always)]
    pub fn simd_lt(self, other: F8) -> M8 {
        self.compare(other, |a, b| a < b)
    }
    #[inline(always)]
    pub fn is_nan(self) -> M8 {
        self.compare(self, |a, _| a.is_nan())
    }
    #[inline(always)]
    pub fn is_finite(self) -> M8 {
        self.compare(self, |a, _| a.is_finite())
    }
}

impl Lane for F8 {
    type Mask = M8;
    type Ctx = ();
    #[inline(always)]
    fn ctx(self) {}
    #[inline(always)]
    fn splat(_: (), v: f64) -> Self {
        F8::splat(v)
    }
    #[inline(always)]
    fn flag(_: (), b: bool) -> M8 {
        M8::from_flags([b; N])
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M8 {
        self.simd_gt(o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M8 {
        self.simd_lt(o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M8 {
        self.simd_eq(o)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> M8 {
        self.simd_ne(o)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> M8 {
        self.compare(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn select(m: M8, t: Self, f: Self) -> Self {
        m.select(t, f)
    }
}

impl M8 {
    /// Flags from booleans.
    #[inline(always)]
    pub fn from_flags(flags: [bool; N]) -> Self {
        M8(flags.map(|b| 0u64.wrapping_sub(u64::from(b))))
    }
    /// The flags as booleans.
    #[cfg(test)]
    #[inline(always)]
    pub fn flags(self) -> [bool; N] {
        self.0.map(|m| m != 0)
    }
    /// Whether any flag is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().any(|&m| m != 0)
    }
    /// Sets lane `l`'s flag.
    #[inline(always)]
    pub fn set(&mut self, l: usize, flag: bool) {
        self.0[l] = 0u64.wrapping_sub(u64::from(flag));
    }
    /// Lane `l`'s flag.
    #[inline(always)]
    pub fn get(self, l: usize) -> bool {
        self.0[l] != 0
    }
    /// `t` where the flag is set, else `f` (a bitwise blend: exact for every value, NaN too).
    #[inline(always)]
    pub fn select(self, t: F8, f: F8) -> F8 {
        let mut out = [0.0; N];
        for l in 0..N {
            let m = self.0[l];
            out[l] = f64::from_bits((t.0[l].to_bits() & m) | (f.0[l].to_bits() & !m));
        }
        F8(out)
    }
}

macro_rules! binary {
    ($ty:ident, $trait:ident, $method:ident, $op:tt) => {
        impl $trait for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $method(self, rhs: $ty) -> $ty {
                let mut out = self.0;
                for l in 0..N {
                    out[l] = self.0[l] $op rhs.0[l];
                }
                $ty(out)
            }
        }
    };
}

binary!(F8, Add, add, +);
binary!(F8, Sub, sub, -);
binary!(F8, Mul, mul, *);
binary!(M8, BitAnd, bitand, &);
binary!(M8, BitOr, bitor, |);
binary!(M8, BitXor, bitxor, ^);

impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        let mut out = self.0;
        for v in &mut out {
            *v = -*v;
        }
        F8(out)
    }
}

impl Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        M8(self.0.map(|m| !m))
    }
}

impl AddAssign for F8 {
    #[inline(always)]
    fn add_assign(&mut self, rhs: F8) {
        *self = *self + rhs;
    }
}

impl SubAssign for F8 {
    #[inline(always)]
    fn sub_assign(&mut self, rhs: F8) {
        *self = *self - rhs;
    }
}

impl BitAndAssign for M8 {
    #[inline(always)]
    fn bitand_assign(&mut self, rhs: M8) {
        *self = *self & rhs;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_follow_ieee_and_rust_comparisons() {
        let a = F8([1.0, -0.0, f64::NAN, 2.0, f64::INFINITY, -1.0, 0.5, 3.0]);
        let b = F8::splat(0.0);
        let flags = |m: M8| m.flags();
        assert_eq!(
            flags(a.simd_eq(b)),
            [false, true, false, false, false, false, false, false]
        );
        assert_eq!(
            flags(a.simd_ne(b)),
            [true, false, true, true, true, true, true, true]
        );
        assert_eq!(
            flags(a.simd_gt(b)),
            [true, false, false, true, true, false, true, true]
        );
        assert!(flags(a.is_nan())[2]);
        let finite = flags(a.is_finite());
        assert!(!finite[4] && !finite[2] && finite[0]);
        assert_eq!(M8::from_flags(flags(a.simd_gt(b))), a.simd_gt(b));
        assert_eq!(
            flags(!a.simd_gt(b) & a.simd_ne(b)),
            flags(a.simd_lt(b) | a.is_nan())
        );
        let s = a.simd_gt(b).select(a, -a);
        assert_eq!(s.0[5], 1.0);
        assert_eq!((a * F8::splat(2.0) - a).0[3], 2.0);
    }
}
