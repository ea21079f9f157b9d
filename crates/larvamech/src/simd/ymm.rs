//! Eight `f64` lanes in two AVX2 registers, through `pulp`'s safe intrinsics: the long-body
//! path's lane type (`integrators/long.rs`) on a CPU with AVX2 but not AVX-512; and [`Y4`], four
//! lanes in one register, the compact one-body path's (`integrators/compact.rs`).
//!
//! The portable [`F8`](super::F8) compiled for AVX2 spends much of a step converting its masks
//! between vector bit patterns and flags; here a mask is the bit pattern a `vcmppd` writes, kept
//! as such (`and`, `or`, `xor` and `vblendvpd` take it directly). Every lane does the IEEE
//! operation of the other lane types (no fused multiply–add), so results stay bit-identical.

use super::{Eight, Lane};
use crate::laws::Band;
use crate::laws::drive::{Phasor, Turn};
use pulp::cast;
use pulp::x86::V3;
use std::arch::x86_64::{
    __m128d, __m256d, __m256i, _CMP_EQ_OQ, _CMP_GE_OQ, _CMP_GT_OQ, _CMP_LT_OQ, _CMP_NEQ_UQ,
    _CMP_UNORD_Q,
};
use std::ops::{Add, BitAnd, BitOr, BitXor, Mul, Neg, Not, Sub};

/// Eight lanes in two `ymm` registers (lanes 0–3, 4–7), with the token that proves AVX2 is
/// there. Aligned to its size, so that rows in memory never straddle a cache line.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct Y8 {
    s: V3,
    lo: __m256d,
    hi: __m256d,
}

/// Eight flags as the all-ones or all-zeros lanes of two `ymm` registers.
#[derive(Clone, Copy)]
pub(crate) struct YM {
    s: V3,
    lo: __m256d,
    hi: __m256d,
}

impl Y8 {
    #[inline(always)]
    fn with(self, lo: __m256d, hi: __m256d) -> Y8 {
        Y8 { s: self.s, lo, hi }
    }
    #[inline(always)]
    fn cmp<const OP: i32>(self, o: Y8) -> YM {
        let a = self.s.avx;
        YM {
            s: self.s,
            lo: a._mm256_cmp_pd::<OP>(self.lo, o.lo),
            hi: a._mm256_cmp_pd::<OP>(self.hi, o.hi),
        }
    }
    /// `[a1, a2, a3, b0]`: one register's lanes moved down by one, the next one's first after.
    #[inline(always)]
    fn down(s: V3, a: __m256d, b: __m256d) -> __m256d {
        let t = s.avx._mm256_permute2f128_pd::<0x21>(a, b);
        s.avx._mm256_shuffle_pd::<0b0101>(a, t)
    }
    /// `[a3, b0, b1, b2]`: one register's last lane, then the next one's moved up by one.
    #[inline(always)]
    fn up(s: V3, a: __m256d, b: __m256d) -> __m256d {
        let t = s.avx._mm256_permute2f128_pd::<0x21>(a, b);
        s.avx._mm256_shuffle_pd::<0b0101>(t, b)
    }
    /// Lanes `1..8` of `lo`, then lane 0 of `hi`.
    #[inline(always)]
    pub(crate) fn right(lo: Y8, hi: Y8) -> Y8 {
        let s = lo.s;
        lo.with(Y8::down(s, lo.lo, lo.hi), Y8::down(s, lo.hi, hi.lo))
    }
    /// Lane 7 of `prev`, then lanes `0..7` of `cur`.
    #[inline(always)]
    pub(crate) fn left(prev: Y8, cur: Y8) -> Y8 {
        let s = cur.s;
        cur.with(Y8::up(s, prev.hi, cur.lo), Y8::up(s, cur.lo, cur.hi))
    }
    /// Lane 0 in every lane (one `vpermpd`).
    #[inline(always)]
    pub(crate) fn first(self) -> Y8 {
        let x = self.s.avx2._mm256_permute4x64_pd::<0>(self.lo);
        self.with(x, x)
    }
}

macro_rules! arithmetic {
    ($trait:ident, $method:ident, $op:ident) => {
        impl $trait for Y8 {
            type Output = Y8;
            #[inline(always)]
            fn $method(self, o: Y8) -> Y8 {
                let a = self.s.avx;
                self.with(a.$op(self.lo, o.lo), a.$op(self.hi, o.hi))
            }
        }
    };
}
arithmetic!(Add, add, _mm256_add_pd);
arithmetic!(Sub, sub, _mm256_sub_pd);
arithmetic!(Mul, mul, _mm256_mul_pd);

impl Neg for Y8 {
    type Output = Y8;
    #[inline(always)]
    fn neg(self) -> Y8 {
        let a = self.s.avx;
        let sign = a._mm256_set1_pd(-0.0);
        self.with(
            a._mm256_xor_pd(self.lo, sign),
            a._mm256_xor_pd(self.hi, sign),
        )
    }
}

macro_rules! logic {
    ($trait:ident, $method:ident, $op:ident) => {
        impl $trait for YM {
            type Output = YM;
            #[inline(always)]
            fn $method(self, o: YM) -> YM {
                let a = self.s.avx;
                YM {
                    s: self.s,
                    lo: a.$op(self.lo, o.lo),
                    hi: a.$op(self.hi, o.hi),
                }
            }
        }
    };
}
logic!(BitAnd, bitand, _mm256_and_pd);
logic!(BitOr, bitor, _mm256_or_pd);
logic!(BitXor, bitxor, _mm256_xor_pd);

impl Not for YM {
    type Output = YM;
    #[inline(always)]
    fn not(self) -> YM {
        self ^ Y8::flag(self.s, true)
    }
}

impl Lane for Y8 {
    type Mask = YM;
    type Ctx = V3;
    #[inline(always)]
    fn ctx(self) -> V3 {
        self.s
    }
    #[inline(always)]
    fn splat(s: V3, v: f64) -> Y8 {
        let x = s.avx._mm256_set1_pd(v);
        Y8 { s, lo: x, hi: x }
    }
    #[inline(always)]
    fn flag(s: V3, b: bool) -> YM {
        let x: __m256d = cast([if b { u64::MAX } else { 0 }; 4]);
        YM { s, lo: x, hi: x }
    }
    #[inline(always)]
    fn gt(self, o: Y8) -> YM {
        self.cmp::<_CMP_GT_OQ>(o)
    }
    #[inline(always)]
    fn lt(self, o: Y8) -> YM {
        self.cmp::<_CMP_LT_OQ>(o)
    }
    #[inline(always)]
    fn eq(self, o: Y8) -> YM {
        self.cmp::<_CMP_EQ_OQ>(o)
    }
    #[inline(always)]
    fn ne(self, o: Y8) -> YM {
        self.cmp::<_CMP_NEQ_UQ>(o)
    }
    #[inline(always)]
    fn ge(self, o: Y8) -> YM {
        self.cmp::<_CMP_GE_OQ>(o)
    }
    #[inline(always)]
    fn select(m: YM, t: Y8, f: Y8) -> Y8 {
        let a = t.s.avx;
        t.with(
            a._mm256_blendv_pd(f.lo, t.lo, m.lo),
            a._mm256_blendv_pd(f.hi, t.hi, m.hi),
        )
    }
    // A mask is a compare's bit pattern, all ones or all zeros in each lane: `and` keeps.
    #[inline(always)]
    fn keep(m: YM, t: Y8) -> Y8 {
        let a = t.s.avx;
        t.with(a._mm256_and_pd(m.lo, t.lo), a._mm256_and_pd(m.hi, t.hi))
    }
    #[inline(always)]
    fn clear(m: YM, f: Y8) -> Y8 {
        let a = f.s.avx;
        f.with(
            a._mm256_andnot_pd(m.lo, f.lo),
            a._mm256_andnot_pd(m.hi, f.hi),
        )
    }
}

impl YM {
    /// The flags as bits (lane `l`: bit `l`).
    #[inline(always)]
    fn bits(self) -> u32 {
        let a = self.s.avx;
        (a._mm256_movemask_pd(self.lo) | a._mm256_movemask_pd(self.hi) << 4) as u32
    }
}

impl Eight for Y8 {
    fn available() -> Option<V3> {
        V3::try_new()
    }
    #[inline(always)]
    fn from_array(s: V3, lanes: [f64; 8]) -> Y8 {
        let [a, b, c, d, e, f, g, h] = lanes;
        Y8 {
            s,
            lo: cast([a, b, c, d]),
            hi: cast([e, f, g, h]),
        }
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 8] {
        let lo: [f64; 4] = cast(self.lo);
        let hi: [f64; 4] = cast(self.hi);
        [lo[0], lo[1], lo[2], lo[3], hi[0], hi[1], hi[2], hi[3]]
    }
    #[inline(always)]
    fn is_nan(self) -> YM {
        self.cmp::<_CMP_UNORD_Q>(self)
    }
    #[inline(always)]
    fn non_finite(self) -> YM {
        // `x - x` is 0 for a finite `x` and NaN for an infinite or NaN one.
        #[allow(clippy::eq_op)]
        let d = self - self;
        d.cmp::<_CMP_UNORD_Q>(d)
    }
    #[inline(always)]
    fn any(m: YM) -> bool {
        m.bits() != 0
    }
    #[inline(always)]
    fn get(m: YM, l: usize) -> bool {
        m.bits() >> l & 1 == 1
    }
    #[inline(always)]
    fn set(m: &mut YM, l: usize, flag: bool) {
        let mut lo: [u64; 4] = cast(m.lo);
        let mut hi: [u64; 4] = cast(m.hi);
        let word = if flag { u64::MAX } else { 0 };
        if l < 4 {
            lo[l] = word;
        } else {
            hi[l - 4] = word;
        }
        m.lo = cast(lo);
        m.hi = cast(hi);
    }
    #[inline(always)]
    fn vectorize<R>(s: V3, f: impl FnOnce() -> R) -> R {
        s.vectorize(f)
    }
}

/// Four `f64` lanes in one AVX2 register: the compact one-body path's register on a CPU with
/// AVX2 but not AVX-512 (`integrators/compact.rs`), where a body of up to 16 nodes is four of
/// them.
#[derive(Clone, Copy)]
pub(crate) struct Y4 {
    s: V3,
    v: __m256d,
}

/// Four flags as the all-ones or all-zeros lanes of one `ymm` register.
#[derive(Clone, Copy)]
pub(crate) struct Y4M {
    s: V3,
    v: __m256d,
}

impl Y4 {
    #[inline(always)]
    fn with(self, v: __m256d) -> Y4 {
        Y4 { s: self.s, v }
    }
    #[inline(always)]
    fn cmp<const OP: i32>(self, o: Y4) -> Y4M {
        Y4M {
            s: self.s,
            v: self.s.avx._mm256_cmp_pd::<OP>(self.v, o.v),
        }
    }
    /// The four lanes, from `lanes[0..4]`.
    #[inline(always)]
    pub(crate) fn from_lanes(s: V3, lanes: [f64; 4]) -> Y4 {
        Y4 { s, v: cast(lanes) }
    }
    /// The four lanes.
    #[inline(always)]
    pub(crate) fn to_lanes(self) -> [f64; 4] {
        cast(self.v)
    }
    /// `[a1, a2, a3, b0]`: each lane's right neighbour across two consecutive registers.
    #[inline(always)]
    pub(crate) fn down(a: Y4, b: Y4) -> Y4 {
        a.with(Y8::down(a.s, a.v, b.v))
    }
    /// `[a3, b0, b1, b2]`: each lane of `b`'s left neighbour across two consecutive registers.
    #[inline(always)]
    pub(crate) fn up(a: Y4, b: Y4) -> Y4 {
        b.with(Y8::up(b.s, a.v, b.v))
    }
    /// Lane `l` of the result is the lane of `self` that lane `l` of `index` names (an index
    /// vector of [`Y4::index`]): one `vpermps`, which moves the bits as they are.
    #[inline(always)]
    pub(crate) fn permute(self, index: __m256i) -> Y4 {
        let s = self.s;
        self.with(
            s.avx._mm256_castps_pd(
                s.avx2
                    ._mm256_permutevar8x32_ps(s.avx._mm256_castpd_ps(self.v), index),
            ),
        )
    }
    /// The index vector that gives lane `l` the lane `lanes[l]` (its two 32-bit halves).
    pub(crate) fn index(lanes: [usize; 4]) -> __m256i {
        let halves: [u32; 8] = std::array::from_fn(|i| (2 * lanes[i / 2] + i % 2) as u32);
        cast(halves)
    }
    /// The stick rule's velocity (`Register::stick` in `integrators/compact.rs`) in three
    /// instructions: `vmaxpd(raw, +0)` is `raw > 0 ? raw : +0` (a NaN or a zero gives `+0`),
    /// forward's rule; `vminpd(+0, raw)` is `0 < raw ? +0 : raw`, backward's (`raw >= 0` stops)
    /// but on a `raw` of `-0`, which a lane with `v < 0` never has (`v + h·a` is `-0` only when
    /// both terms are). The case is the sign of `way` ([`Y4::friction`]'s), which `vblendvpd`
    /// reads: the velocity's where it is not 0, so the sliding lanes get their rule. A lane at
    /// rest must keep `raw` (no stick rule), and does: held, its `raw` is `±0 + h·(+0) = +0`,
    /// which both rules keep; breaking away, `way` is its force's sign, and its `raw` has that
    /// sign too (or is a zero of it, from an `h·a` that underflows), which that way's rule keeps:
    /// forward, `f > γ_fb γ ≥ γ_fb γ_ks γ` (as rounded, `γ_ks ≤ 1`), so `ẍ = f - γ_fb γ_ks γ > 0`;
    /// backward, `f < -γ ≤ -γ_ks γ`, so `ẍ = f + γ_ks γ < 0`; and `h > 0`. So no mask of the
    /// motion, not even `rest`, is kept live from the friction table to here.
    #[inline(always)]
    pub(crate) fn stick(way: Y4, raw: Y4) -> Y4 {
        let a = raw.s.avx;
        let zero = a._mm256_setzero_pd();
        let forward = a._mm256_max_pd(raw.v, zero);
        let backward = a._mm256_min_pd(zero, raw.v);
        raw.with(a._mm256_blendv_pd(forward, backward, way.v))
    }
    /// The friction table (`Register::friction` in `integrators/compact.rs`) with the motion
    /// read from signs: a lane slides the way its velocity points, or, at rest, the way its
    /// force does when outside the band (`f > γ_fb γ ≥ 0`, `f < -γ ≤ 0`; else it is held, a NaN
    /// force too), so one `vblendvpd` on that sign picks the kinetic term, and no mask of the
    /// velocity's direction is made. Returns `ẍ`, the held lanes, the lanes breaking away and
    /// that sign (`way`, for [`Y4::stick`]).
    #[inline(always)]
    pub(crate) fn friction(band: &Band<Y4>, v: Y4, rest: Y4M, f: Y4) -> (Y4, Y4M, Y4M, Y4) {
        let a = f.s.avx;
        let out = f.gt(band.forward_static) | f.lt(band.neg_backward_static);
        let held = a._mm256_andnot_pd(out.v, rest.v);
        let breaking = rest & out;
        let way = a._mm256_blendv_pd(v.v, f.v, rest.v);
        let kinetic = a._mm256_blendv_pd(band.neg_forward_kinetic.v, band.backward_kinetic.v, way);
        let acc = a._mm256_andnot_pd(held, a._mm256_add_pd(f.v, kinetic));
        let held = Y4M { s: f.s, v: held };
        (f.with(acc), held, breaking, f.with(way))
    }
    /// `drive::turn` of one phasor: `[c, s]·cos ωh + [s, c]·[-sin ωh, sin ωh]`, each lane
    /// rounded as there (`x - y` is `x + (-y)`, and a product's rounding is symmetric, so
    /// `s·(-sin ωh)` is `-(s sin ωh)`): a multiply, a multiply by a constant of the loop and an
    /// add (`vaddsubpd`, which the same would take, LLVM splits into an add, a subtract and a
    /// blend).
    #[inline(always)]
    pub(crate) fn turn(s: V3, p: Phasor<f64>, r: Turn<f64>) -> Phasor<f64> {
        let cs: __m128d = cast([p.cos, p.sin]);
        let sc = s.avx._mm_permute_pd::<1>(cs);
        let a = s.sse2._mm_mul_pd(cs, s.sse2._mm_set1_pd(r.cos));
        let b = s.sse2._mm_mul_pd(sc, cast([-r.sin, r.sin]));
        let [cos, sin]: [f64; 2] = cast(s.sse2._mm_add_pd(a, b));
        Phasor { cos, sin }
    }
    /// `t` where `m` is set, else the lane of `off`, given that `off` is `+0` where `m` is
    /// set: `(t & m) | off`, the select of `t` and `off` in an `and` and an `or`, each of which
    /// can take its mask or pattern from memory (a `vblendvpd` needs its mask in a register).
    #[inline(always)]
    pub(crate) fn keep_or(m: Y4M, t: Y4, off: Y4) -> Y4 {
        let a = t.s.avx;
        t.with(a._mm256_or_pd(a._mm256_and_pd(t.v, m.v), off.v))
    }
    /// Lanes that are infinite or NaN.
    #[inline(always)]
    pub(crate) fn non_finite(self) -> Y4M {
        // `x - x` is 0 for a finite `x` and NaN for an infinite or NaN one.
        #[allow(clippy::eq_op)]
        let d = self - self;
        d.cmp::<_CMP_UNORD_Q>(d)
    }
}

impl Y4M {
    /// The flags as bits (lane `l`: bit `l`).
    #[inline(always)]
    pub(crate) fn bits(self) -> u32 {
        self.s.avx._mm256_movemask_pd(self.v) as u32
    }
    /// Whether any flag is set (one `vtestpd`, no `vmovmskpd` and test).
    #[inline(always)]
    pub(crate) fn any(self) -> bool {
        self.s.avx._mm256_testz_pd(self.v, self.v) == 0
    }
    /// Flag `l` set to `flag`.
    #[inline(always)]
    pub(crate) fn set(&mut self, l: usize, flag: bool) {
        let mut words: [u64; 4] = cast(self.v);
        words[l] = if flag { u64::MAX } else { 0 };
        self.v = cast(words);
    }
    /// The flags whose bit pattern (the one `vblendvpd` reads) is `v`.
    #[inline(always)]
    pub(crate) fn from_pattern(s: V3, v: __m256d) -> Y4M {
        Y4M { s, v }
    }
}

macro_rules! arithmetic4 {
    ($trait:ident, $method:ident, $op:ident) => {
        impl $trait for Y4 {
            type Output = Y4;
            #[inline(always)]
            fn $method(self, o: Y4) -> Y4 {
                self.with(self.s.avx.$op(self.v, o.v))
            }
        }
    };
}
arithmetic4!(Add, add, _mm256_add_pd);
arithmetic4!(Sub, sub, _mm256_sub_pd);
arithmetic4!(Mul, mul, _mm256_mul_pd);

impl Neg for Y4 {
    type Output = Y4;
    #[inline(always)]
    fn neg(self) -> Y4 {
        let a = self.s.avx;
        self.with(a._mm256_xor_pd(self.v, a._mm256_set1_pd(-0.0)))
    }
}

macro_rules! logic4 {
    ($trait:ident, $method:ident, $op:ident) => {
        impl $trait for Y4M {
            type Output = Y4M;
            #[inline(always)]
            fn $method(self, o: Y4M) -> Y4M {
                Y4M {
                    s: self.s,
                    v: self.s.avx.$op(self.v, o.v),
                }
            }
        }
    };
}
logic4!(BitAnd, bitand, _mm256_and_pd);
logic4!(BitOr, bitor, _mm256_or_pd);
logic4!(BitXor, bitxor, _mm256_xor_pd);

impl Not for Y4M {
    type Output = Y4M;
    #[inline(always)]
    fn not(self) -> Y4M {
        self ^ Y4::flag(self.s, true)
    }
}

impl Lane for Y4 {
    type Mask = Y4M;
    type Ctx = V3;
    #[inline(always)]
    fn ctx(self) -> V3 {
        self.s
    }
    #[inline(always)]
    fn splat(s: V3, v: f64) -> Y4 {
        Y4 {
            s,
            v: s.avx._mm256_set1_pd(v),
        }
    }
    #[inline(always)]
    fn flag(s: V3, b: bool) -> Y4M {
        Y4M {
            s,
            v: cast([if b { u64::MAX } else { 0 }; 4]),
        }
    }
    #[inline(always)]
    fn gt(self, o: Y4) -> Y4M {
        self.cmp::<_CMP_GT_OQ>(o)
    }
    #[inline(always)]
    fn lt(self, o: Y4) -> Y4M {
        self.cmp::<_CMP_LT_OQ>(o)
    }
    #[inline(always)]
    fn eq(self, o: Y4) -> Y4M {
        self.cmp::<_CMP_EQ_OQ>(o)
    }
    #[inline(always)]
    fn ne(self, o: Y4) -> Y4M {
        self.cmp::<_CMP_NEQ_UQ>(o)
    }
    #[inline(always)]
    fn ge(self, o: Y4) -> Y4M {
        self.cmp::<_CMP_GE_OQ>(o)
    }
    #[inline(always)]
    fn select(m: Y4M, t: Y4, f: Y4) -> Y4 {
        t.with(t.s.avx._mm256_blendv_pd(f.v, t.v, m.v))
    }
    // As Y8's: a mask is a compare's bit pattern.
    #[inline(always)]
    fn keep(m: Y4M, t: Y4) -> Y4 {
        t.with(t.s.avx._mm256_and_pd(m.v, t.v))
    }
    #[inline(always)]
    fn clear(m: Y4M, f: Y4) -> Y4 {
        f.with(f.s.avx._mm256_andnot_pd(m.v, f.v))
    }
}
