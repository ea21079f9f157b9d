//! Eight `f64` lanes in an AVX-512 register, through `pulp`'s safe intrinsics: the batched
//! engine's lane type on a CPU that has AVX-512.
//!
//! Unlike the portable [`F8`](super::F8), whose masks are vector bit patterns that the
//! compiler converts to and from mask registers, [`Z8`]'s masks are the `k` registers the
//! compares write, and its masked compares are one instruction for `m & (a op b)`: the laws
//! (`crate::laws`) that use them compile to those instructions. Every lane does the IEEE
//! operation of the portable types, so results stay bit-identical.

use super::{Eight, Lane};
use pulp::x86::V4;
use pulp::{Simd, b8, cast, f64x8};
use std::arch::x86_64::{
    __m512i, _CMP_EQ_OQ, _CMP_GE_OQ, _CMP_GT_OQ, _CMP_LT_OQ, _CMP_NEQ_UQ, _CMP_NGT_UQ, _CMP_UNORD_Q,
};
use std::ops::{Add, BitAnd, BitOr, BitXor, Mul, Neg, Not, Sub};

/// Eight lanes in one `zmm` register, with the token that proves AVX-512 is there. Aligned to
/// its size, so that rows in memory never straddle a cache line.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct Z8 {
    s: V4,
    v: f64x8,
}

/// Eight flags in one `k` register.
#[derive(Clone, Copy)]
pub(crate) struct K8(b8);

impl Z8 {
    /// Lane `i` of the result is lane `idx[i]` of `lo` followed by `hi` (indices 0–15).
    #[inline(always)]
    pub(crate) fn permute2(lo: Z8, hi: Z8, idx: __m512i) -> Z8 {
        lo.with(cast(lo.s.avx512f._mm512_permutex2var_pd(
            cast(lo.v),
            idx,
            cast(hi.v),
        )))
    }
    /// Lanes `K..8` of `lo` followed by lanes `0..K` of `hi` (one `valignq`): with `K = 1`,
    /// each lane's right neighbour across two consecutive registers; with `K = 7`, its left.
    #[inline(always)]
    pub(crate) fn shift_in<const K: i32>(lo: Z8, hi: Z8) -> Z8 {
        lo.with(cast(
            lo.s.avx512f
                ._mm512_alignr_epi64::<K>(cast(hi.v), cast(lo.v)),
        ))
    }
    #[inline(always)]
    fn with(self, v: f64x8) -> Z8 {
        Z8 { s: self.s, v }
    }
    #[inline(always)]
    fn cmp<const OP: i32>(self, o: Z8) -> K8 {
        K8(b8(self
            .s
            .avx512f
            ._mm512_cmp_pd_mask::<OP>(cast(self.v), cast(o.v))))
    }
    /// `m & (self OP o)`, one instruction.
    #[inline(always)]
    pub(crate) fn masked<const OP: i32>(self, m: K8, o: Z8) -> K8 {
        K8(b8(self.s.avx512f._mm512_mask_cmp_pd_mask::<OP>(
            m.0.0,
            cast(self.v),
            cast(o.v),
        )))
    }
}

macro_rules! arithmetic {
    ($trait:ident, $method:ident, $op:ident) => {
        impl $trait for Z8 {
            type Output = Z8;
            #[inline(always)]
            fn $method(self, o: Z8) -> Z8 {
                self.with(self.s.$op(self.v, o.v))
            }
        }
    };
}
arithmetic!(Add, add, add_f64s);
arithmetic!(Sub, sub, sub_f64s);
arithmetic!(Mul, mul, mul_f64s);

impl Neg for Z8 {
    type Output = Z8;
    #[inline(always)]
    fn neg(self) -> Z8 {
        self.with(self.s.neg_f64s(self.v))
    }
}

macro_rules! logic {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for K8 {
            type Output = K8;
            #[inline(always)]
            fn $method(self, o: K8) -> K8 {
                K8(b8(self.0.0 $op o.0.0))
            }
        }
    };
}
logic!(BitAnd, bitand, &);
logic!(BitOr, bitor, |);
logic!(BitXor, bitxor, ^);

impl Not for K8 {
    type Output = K8;
    #[inline(always)]
    fn not(self) -> K8 {
        K8(b8(!self.0.0))
    }
}

impl Lane for Z8 {
    type Mask = K8;
    type Ctx = V4;
    #[inline(always)]
    fn ctx(self) -> V4 {
        self.s
    }
    #[inline(always)]
    fn splat(s: V4, v: f64) -> Z8 {
        Z8 {
            s,
            v: s.splat_f64s(v),
        }
    }
    #[inline(always)]
    fn flag(_: V4, b: bool) -> K8 {
        K8(b8(if b { u8::MAX } else { 0 }))
    }
    #[inline(always)]
    fn gt(self, o: Z8) -> K8 {
        self.cmp::<_CMP_GT_OQ>(o)
    }
    #[inline(always)]
    fn lt(self, o: Z8) -> K8 {
        self.cmp::<_CMP_LT_OQ>(o)
    }
    #[inline(always)]
    fn eq(self, o: Z8) -> K8 {
        self.cmp::<_CMP_EQ_OQ>(o)
    }
    #[inline(always)]
    fn select(m: K8, t: Z8, f: Z8) -> Z8 {
        t.with(t.s.select_f64x8(m.0, t.v, f.v))
    }
    #[inline(always)]
    fn ne(self, o: Z8) -> K8 {
        self.cmp::<_CMP_NEQ_UQ>(o)
    }
    #[inline(always)]
    fn ge(self, o: Z8) -> K8 {
        self.cmp::<_CMP_GE_OQ>(o)
    }
    // Each `m & (a op b)` is one masked compare.
    #[inline(always)]
    fn and_gt(self, m: K8, o: Z8) -> K8 {
        self.masked::<_CMP_GT_OQ>(m, o)
    }
    #[inline(always)]
    fn and_lt(self, m: K8, o: Z8) -> K8 {
        self.masked::<_CMP_LT_OQ>(m, o)
    }
    #[inline(always)]
    fn and_ge(self, m: K8, o: Z8) -> K8 {
        self.masked::<_CMP_GE_OQ>(m, o)
    }
    #[inline(always)]
    fn and_ne(self, m: K8, o: Z8) -> K8 {
        self.masked::<_CMP_NEQ_UQ>(m, o)
    }
    /// `!(a > b)` is the unordered "not greater than": true with a NaN.
    #[inline(always)]
    fn and_not_gt(self, m: K8, o: Z8) -> K8 {
        self.masked::<_CMP_NGT_UQ>(m, o)
    }
}

impl Eight for Z8 {
    fn available() -> Option<V4> {
        V4::try_new()
    }
    #[inline(always)]
    fn from_array(s: V4, lanes: [f64; 8]) -> Z8 {
        Z8 { s, v: cast(lanes) }
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 8] {
        cast(self.v)
    }
    #[inline(always)]
    fn is_nan(self) -> K8 {
        self.cmp::<_CMP_UNORD_Q>(self)
    }
    #[inline(always)]
    fn non_finite(self) -> K8 {
        // fpclass 0x99: quiet NaN, signalling NaN, +inf, -inf.
        K8(b8(self
            .s
            .avx512dq
            ._mm512_fpclass_pd_mask::<0x99>(cast(self.v))))
    }
    #[inline(always)]
    fn any(m: K8) -> bool {
        m.0.0 != 0
    }
    #[inline(always)]
    fn get(m: K8, l: usize) -> bool {
        m.0.0 & (1 << l) != 0
    }
    #[inline(always)]
    fn set(m: &mut K8, l: usize, flag: bool) {
        m.0.0 = (m.0.0 & !(1 << l)) | (u8::from(flag) << l);
    }
    #[inline(always)]
    fn vectorize<R>(s: V4, f: impl FnOnce() -> R) -> R {
        s.vectorize(f)
    }
}
