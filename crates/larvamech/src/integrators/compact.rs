//! One body with its nodes in the lanes of vector registers: the fixed step of `src/kernel.rs`
//! for the common body, where a step is a few dozen vector instructions and the whole run
//! between two samples stays in registers. Two register types:
//!
//! * AVX-512 ([`Z8`], eight lanes, up to four registers): `ring` or `open`, 2–32 nodes;
//! * AVX2 ([`Y4`], four lanes, up to four registers, on a CPU without AVX-512): every topology
//!   (`ring`, `ring-passive-link`, `rigid`, `open`), 2–16 nodes. (Longer bodies take the long
//!   path, `src/long.rs`, whose blocks in memory beat registers that would spill.)
//!
//! Passive or strain-rate feedback, with any pinned nodes and any drives, on both.
//!
//! A pinned node is a lane whose static friction limits are `±∞`: its velocity is 0 (a pinned
//! node's always is), so the friction table holds it with `ẍ = +0` and it never slides — what
//! the kernel's `still` gives, at no cost in the loop. A driven node's force gets the sum of its
//! drives' values, which come from the drive clock (`laws::drive`), one scalar phasor per drive
//! broadcast into the lanes of the drive's nodes; a body without drives runs a loop without
//! them, and a body of one drive (the resonance experiments') one that keeps its phasor in
//! registers ([`One`]) instead of walking the clock's vectors at every step.
//!
//! The loop carries only the state (`x`, `ẋ`) from step to step. Each step's ledger terms go
//! to a small buffer and are added to the ledgers once a block of [`TERMS`] steps, in step
//! order, so the sums are the kernel's to the bit; a block also ends where a drive's phasor is
//! next re-anchored, so that the anchor's libm call is outside the loop of steps. Each step is
//! two halves ([`forces`], then [`step`]): the rest test comes between them, so the friction
//! table's masks die before the new state is formed. All three keep fewer values live across
//! the step, which on AVX2's sixteen registers is what decides how much goes through the stack.
//!
//! Node `i` is lane `i % W` of register `i / W` of `R = ⌈N / W⌉` registers (lanes `N..WR` are
//! padding that stays zero).
//! The ring's stencil is two lane permutations: `next` (lane `i` gets lane `i + 1`, the head
//! gets the tail for a `ring`, itself otherwise) and `prev` (lane `i` gets lane `i - 1`, the
//! tail gets the head). With them, segment `j` lives in lane `j`: a body without the link
//! segment (`open`, `rigid`) has its missing link join the head to itself, so its tension is
//! exactly `+0`, which is what the kernel uses for it. Padding lanes point at themselves and feel
//! no force. The `ring-passive-link` link's lane gets no muscle tension (a select, not `+ 0`,
//! as the kernel: `-0 + 0` is `+0`), and the `rigid` pair's lanes both get the mean of the two
//! ends' forces, `½ (F_0 + F_{N-1})`, which each then puts through the friction table with its
//! own velocity and band: the kernel's one friction law for the pair (on the tail's velocity
//! and pin), twice. They agree because the model keeps the pair's velocities equal
//! (`State::new`) and pins both ends when one is pinned (`Model::new`).
//!
//! Every lane does exactly the operations of [`kernel::step`](crate::kernel) on its node and
//! segment, in the same order, and the ledger is kept per node and segment as there: the results
//! are the kernel's to the bit (`fixed_step::tests` compares the two paths on every body this
//! CPU's path takes). On AVX-512 a lane's neighbour is always in its own register or the next
//! one (the last register's next is the first, since the head is in it), so each permutation is
//! one two-register `vpermt2pd` per register. On AVX2 it is the two-instruction shift across two
//! registers, `[a1, a2, a3, b0]` or `[a3, b0, b1, b2]`, and, in the registers that hold an end
//! of the body, a `vpermps` and a blend whose lanes were chosen when the run began ([`Shift`]):
//! the same instructions for every body, so that the loop has no branch on the topology or the
//! padding (the step is a few hundred instructions on three registers; its tests were a fifth
//! of them).

use super::kernel::{Coefficients, Rows, Shape, muscles};
use crate::laws::drive::{Clock, One, Phasor, Turn};
use crate::laws::{self, Band};
use crate::ledger::Tally;
use crate::model::first_non_finite;
use crate::simd::Lane;
use crate::simd::ymm::{Y4, Y4M};
use crate::simd::zmm::{K8, Z8};
use pulp::x86::{V3, V4};
use std::arch::x86_64::{__m256d, __m256i, __m512i};
use std::ops::{Add, BitAnd, BitOr, BitXor, Mul, Neg, Not, Sub};

/// The most lanes a body takes (four AVX-512 registers).
pub(crate) const MAX_NODES: usize = 32;

/// A vector register the compact path holds nodes in (module docs): its lanes, masks and the
/// neighbour permutations of `R` registers.
pub(crate) trait Register: Lane {
    /// Lanes per register.
    const W: usize;
    /// A neighbour permutation of `R` registers: toward lane `i + 1` (`next`, its source in the
    /// lane's register or the next one) if `NEXT`, else toward lane `i - 1` (`prev`, in the
    /// lane's register or the one before). The direction is in the type, so that the loop's
    /// permutations are compiled for it, without a test.
    type Stencil<const R: usize, const NEXT: bool>: Copy;
    /// The permutation that gives lane `g` of a body of `n` nodes the lane `to[g]`: the
    /// neighbour `NEXT` says, the lane itself (padding, the `open` head), or the lane that wraps
    /// around the ring. Panics on a `to` the register's permutations cannot do.
    fn stencil<const R: usize, const NEXT: bool>(
        to: &[u64; MAX_NODES],
        n: usize,
    ) -> Self::Stencil<R, NEXT>;
    /// `regs` permuted by `p`.
    fn permute<const R: usize, const NEXT: bool>(
        regs: &[Self; R],
        p: &Self::Stencil<R, NEXT>,
    ) -> [Self; R];
    /// Lane `l` of `regs` (lane `l % W` of register `l / W`) in every lane.
    fn broadcast<const R: usize>(regs: &[Self; R], l: usize) -> Self;
    /// A register of the lanes `lanes[0..W]`.
    fn from_lanes(ctx: Self::Ctx, lanes: &[f64]) -> Self;
    /// The lanes into `out[0..W]`.
    fn write_lanes(self, out: &mut [f64]);
    /// Lanes that are infinite or NaN.
    fn non_finite(self) -> Self::Mask;
    /// Whether any flag is set.
    fn any(m: Self::Mask) -> bool;
    /// The flags as bits (lane `l`: bit `l`).
    fn bits(m: Self::Mask) -> u32;
    /// Flag `l`.
    #[cfg(test)]
    fn get(m: Self::Mask, l: usize) -> bool;
    /// Flag `l` set to `flag`.
    fn set(m: &mut Self::Mask, l: usize, flag: bool);
    /// The stick rule's velocity (`laws::stops_sliding`, then `+0` on the stopped lanes) of
    /// lanes whose velocity was `v`, at rest where `rest` is set, and would be `raw`: `raw` at
    /// rest; sliding backward (`v < 0`), `+0` where `raw >= 0`; forward, `+0` where `!(raw > 0)`.
    /// (`way` is the friction table's, [`Held::way`], for a register that reads the case from
    /// it.)
    #[inline(always)]
    fn stick(v: Self, rest: Self::Mask, way: Self, raw: Self) -> Self {
        let _ = way;
        let zero = Self::splat(raw.ctx(), 0.0);
        let forward = Self::keep(raw.gt(zero), raw);
        let backward = Self::clear(raw.ge(zero), raw);
        Self::select(rest, raw, Self::select(v.lt(zero), backward, forward))
    }
    /// The friction table (`laws::friction`) of lanes of velocity `v`, at rest where `rest`,
    /// under force `f`: the acceleration, the lanes held by static friction, and the lanes that
    /// break away from rest (the only ones that can start a movement).
    #[inline(always)]
    fn friction(band: &Band<Self>, v: Self, rest: Self::Mask, f: Self) -> Held<Self> {
        let zero = Self::splat(v.ctx(), 0.0);
        let m = laws::Motion {
            forward: v.gt(zero),
            backward: v.lt(zero),
            rest,
        };
        let fr = laws::friction(band, &m, f);
        let sliding = fr.sliding();
        Held {
            a: fr.a,
            held: !sliding,
            breaking: rest & sliding,
            way: v,
        }
    }
    /// `t` where `m` is set, else `-0`, given `off`: `+0` where `m` is set, `-0` elsewhere
    /// (the drive force of a register's lanes, [`drive_at`]).
    #[inline(always)]
    fn or_neg_zero(m: Self::Mask, t: Self, off: Self) -> Self {
        let _ = off;
        Self::select(m, t, Self::splat(t.ctx(), -0.0))
    }
    /// [`drive::turn`](crate::laws::drive::turn) of one phasor, its operations in the
    /// register's instructions.
    #[inline(always)]
    fn turn(_: Self::Ctx, p: Phasor<f64>, r: Turn<f64>) -> Phasor<f64> {
        crate::laws::drive::turn(p, r)
    }
}

/// What the friction table says of a register's lanes ([`Register::friction`]).
#[derive(Clone, Copy)]
pub(crate) struct Held<Z: Lane> {
    /// `ẍ`.
    pub a: Z,
    /// Held by static friction (at rest and within the band).
    pub held: Z::Mask,
    /// At rest and not held.
    pub breaking: Z::Mask,
    /// Which way each lane slides or would, in its sign (set: backward): the velocity's, or at
    /// rest the force's. ([`Register::stick`] on AVX2 reads its case from it.)
    pub way: Z,
}

/// `WR` lanes in `R` registers.
#[derive(Clone, Copy)]
pub(crate) struct Pair<Z, const R: usize>([Z; R]);

/// `WR` lane flags in `R` mask registers.
#[derive(Clone, Copy)]
pub(crate) struct Flags<Z: Lane, const R: usize>([Z::Mask; R]);

// Every register-wise operation is a plain loop, not `array::from_fn` or `map`: closures are
// compiled apart from the vectorised function that runs them, without its instruction set, and
// each intrinsic then becomes a call (40x slower, measured).
macro_rules! each {
    ($out:expr, |$r:ident| $e:expr) => {{
        let mut out = $out;
        for $r in 0..R {
            out[$r] = $e;
        }
        out
    }};
}

macro_rules! registerwise {
    ($trait:ident, $method:ident) => {
        impl<Z: Register, const R: usize> $trait for Pair<Z, R> {
            type Output = Pair<Z, R>;
            #[inline(always)]
            fn $method(self, o: Pair<Z, R>) -> Pair<Z, R> {
                Pair(each!(self.0, |r| self.0[r].$method(o.0[r])))
            }
        }
    };
}
registerwise!(Add, add);
registerwise!(Sub, sub);
registerwise!(Mul, mul);

macro_rules! flagwise {
    ($trait:ident, $method:ident) => {
        impl<Z: Register, const R: usize> $trait for Flags<Z, R> {
            type Output = Flags<Z, R>;
            #[inline(always)]
            fn $method(self, o: Flags<Z, R>) -> Flags<Z, R> {
                Flags(each!(self.0, |r| self.0[r].$method(o.0[r])))
            }
        }
    };
}
flagwise!(BitAnd, bitand);
flagwise!(BitOr, bitor);
flagwise!(BitXor, bitxor);

impl<Z: Register, const R: usize> Neg for Pair<Z, R> {
    type Output = Pair<Z, R>;
    #[inline(always)]
    fn neg(self) -> Pair<Z, R> {
        Pair(each!(self.0, |r| -self.0[r]))
    }
}

/// `R` registers as one lane type of `WR` lanes, so that the laws (`crate::laws`) run on a
/// body whose nodes are the lanes; the masked compares are the register's (on AVX-512, the
/// one-instruction ones).
impl<Z: Register, const R: usize> Lane for Pair<Z, R> {
    type Mask = Flags<Z, R>;
    type Ctx = Z::Ctx;
    #[inline(always)]
    fn ctx(self) -> Z::Ctx {
        self.0[0].ctx()
    }
    #[inline(always)]
    fn splat(s: Z::Ctx, v: f64) -> Self {
        Pair([Z::splat(s, v); R])
    }
    #[inline(always)]
    fn flag(s: Z::Ctx, b: bool) -> Flags<Z, R> {
        Flags([Z::flag(s, b); R])
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Flags<Z, R> {
        Flags(each!(self.none(), |r| self.0[r].gt(o.0[r])))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Flags<Z, R> {
        Flags(each!(self.none(), |r| self.0[r].lt(o.0[r])))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Flags<Z, R> {
        Flags(each!(self.none(), |r| self.0[r].eq(o.0[r])))
    }
    #[inline(always)]
    fn ne(self, o: Self) -> Flags<Z, R> {
        Flags(each!(self.none(), |r| self.0[r].ne(o.0[r])))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Flags<Z, R> {
        Flags(each!(self.none(), |r| self.0[r].ge(o.0[r])))
    }
    #[inline(always)]
    fn select(m: Flags<Z, R>, t: Self, f: Self) -> Self {
        Pair(each!(t.0, |r| Z::select(m.0[r], t.0[r], f.0[r])))
    }
    // The register's own `keep` and `clear` (one `and`/`andnot` on AVX2), not the default's
    // select against zero, which LLVM rebuilds the mask for.
    #[inline(always)]
    fn keep(m: Flags<Z, R>, t: Self) -> Self {
        Pair(each!(t.0, |r| Z::keep(m.0[r], t.0[r])))
    }
    #[inline(always)]
    fn clear(m: Flags<Z, R>, f: Self) -> Self {
        Pair(each!(f.0, |r| Z::clear(m.0[r], f.0[r])))
    }
    #[inline(always)]
    fn and_gt(self, m: Flags<Z, R>, o: Self) -> Flags<Z, R> {
        Flags(each!(m.0, |r| self.0[r].and_gt(m.0[r], o.0[r])))
    }
    #[inline(always)]
    fn and_lt(self, m: Flags<Z, R>, o: Self) -> Flags<Z, R> {
        Flags(each!(m.0, |r| self.0[r].and_lt(m.0[r], o.0[r])))
    }
    #[inline(always)]
    fn and_ge(self, m: Flags<Z, R>, o: Self) -> Flags<Z, R> {
        Flags(each!(m.0, |r| self.0[r].and_ge(m.0[r], o.0[r])))
    }
    #[inline(always)]
    fn and_ne(self, m: Flags<Z, R>, o: Self) -> Flags<Z, R> {
        Flags(each!(m.0, |r| self.0[r].and_ne(m.0[r], o.0[r])))
    }
    #[inline(always)]
    fn and_not_gt(self, m: Flags<Z, R>, o: Self) -> Flags<Z, R> {
        Flags(each!(m.0, |r| self.0[r].and_not_gt(m.0[r], o.0[r])))
    }
}

impl<Z: Register, const R: usize> Not for Flags<Z, R> {
    type Output = Flags<Z, R>;
    #[inline(always)]
    fn not(self) -> Flags<Z, R> {
        Flags(each!(self.0, |r| !self.0[r]))
    }
}

impl<Z: Register, const R: usize> Flags<Z, R> {
    /// Lane `i` set where bit `i` of `bits` is.
    #[inline(always)]
    fn from_bits(s: Z::Ctx, bits: u32) -> Self {
        let mut out = [Z::flag(s, false); R];
        for (r, k) in out.iter_mut().enumerate() {
            for l in 0..Z::W {
                Z::set(k, l, bits >> (Z::W * r + l) & 1 == 1);
            }
        }
        Flags(out)
    }
    /// The flags as bits (lane `i`: bit `i`).
    #[inline(always)]
    fn bits(self) -> u32 {
        let mut bits = 0;
        for r in 0..R {
            bits |= Z::bits(self.0[r]) << (Z::W * r);
        }
        bits
    }
    /// Whether every flag is set.
    #[inline(always)]
    fn all(self) -> bool {
        let mut all = self.0[0];
        for r in 1..R {
            all = all & self.0[r];
        }
        !Z::any(!all)
    }
    #[inline(always)]
    fn any(self) -> bool {
        let mut any = self.0[0];
        for r in 1..R {
            any = any | self.0[r];
        }
        Z::any(any)
    }
}

impl<Z: Register, const R: usize> Pair<Z, R> {
    /// No flag set (the start of a register-wise loop).
    #[inline(always)]
    fn none(self) -> [Z::Mask; R] {
        [Z::flag(self.ctx(), false); R]
    }
    /// The registers added: infinite or NaN in a lane if any register is there (or, rarely, if
    /// finite lanes overflow), a test of finiteness that may give false alarms but misses none.
    #[inline(always)]
    fn sum_registers(self) -> Z {
        let mut sum = self.0[0];
        for r in 1..R {
            sum = sum + self.0[r];
        }
        sum
    }
    /// Lanes that are infinite or NaN (the lane types' test).
    #[cfg(test)]
    #[inline(always)]
    fn non_finite(self) -> Flags<Z, R> {
        Flags(each!(self.none(), |r| self.0[r].non_finite()))
    }
    /// Lane `i` of the result is lane `to[i]` of `self` (the stencil's).
    #[inline(always)]
    fn permute<const NEXT: bool>(self, p: &Z::Stencil<R, NEXT>) -> Self {
        Pair(Z::permute::<R, NEXT>(&self.0, p))
    }
    /// Lane `l` in every lane.
    #[inline(always)]
    fn broadcast(self, l: usize) -> Self {
        Pair([Z::broadcast(&self.0, l); R])
    }
    /// The first `xs.len()` lanes from `xs`, zeros after.
    #[inline(always)]
    fn load(s: Z::Ctx, xs: &[f64]) -> Self {
        let mut lanes = [0.0; MAX_NODES];
        lanes[..xs.len()].copy_from_slice(xs);
        let mut out = [Z::splat(s, 0.0); R];
        for (r, z) in out.iter_mut().enumerate() {
            *z = Z::from_lanes(s, &lanes[Z::W * r..Z::W * (r + 1)]);
        }
        Pair(out)
    }
    /// The lanes, in order (the first `WR` of the array).
    #[inline(always)]
    fn lanes(self) -> [f64; MAX_NODES] {
        let mut lanes = [0.0; MAX_NODES];
        for (r, z) in self.0.iter().enumerate() {
            z.write_lanes(&mut lanes[Z::W * r..Z::W * (r + 1)]);
        }
        lanes
    }
    /// The first `xs.len()` lanes into `xs`.
    #[inline(always)]
    fn store(self, xs: &mut [f64]) {
        let n = xs.len();
        xs.copy_from_slice(&self.lanes()[..n]);
    }
}

/// An AVX-512 lane permutation of `R` registers: register `r` of the result is drawn from
/// registers `sources[r]` (a pair, possibly the same one twice) by the index vector `index[r]`
/// (0–7 the first, 8–15 the second).
#[derive(Clone, Copy)]
pub(crate) struct Permutation<const R: usize> {
    sources: [(usize, usize); R],
    index: [__m512i; R],
}

impl Register for Z8 {
    const W: usize = 8;
    type Stencil<const R: usize, const NEXT: bool> = Permutation<R>;
    /// Each lane's source must lie in register `(g / 8 + shift) mod R` or the register after it
    /// (`shift` is 0 for `next`, `R - 1` for `prev`).
    fn stencil<const R: usize, const NEXT: bool>(
        to: &[u64; MAX_NODES],
        _n: usize,
    ) -> Permutation<R> {
        let shift = if NEXT { 0 } else { R - 1 };
        let sources: [(usize, usize); R] =
            std::array::from_fn(|r| ((r + shift) % R, (r + shift + 1) % R));
        let index = std::array::from_fn(|r| {
            let (a, b) = sources[r];
            let lanes: [u64; 8] = std::array::from_fn(|j| {
                let source = to[8 * r + j] as usize;
                let register = source / 8;
                let offset = (source % 8) as u64;
                if register == a {
                    offset
                } else {
                    debug_assert_eq!(register, b, "a neighbour two registers away");
                    8 + offset
                }
            });
            pulp::cast(lanes)
        });
        Permutation { sources, index }
    }
    #[inline(always)]
    fn permute<const R: usize, const NEXT: bool>(regs: &[Z8; R], p: &Permutation<R>) -> [Z8; R] {
        each!(*regs, |r| {
            let (a, b) = p.sources[r];
            Z8::permute2(regs[a], regs[b], p.index[r])
        })
    }
    #[inline(always)]
    fn broadcast<const R: usize>(regs: &[Z8; R], l: usize) -> Z8 {
        let z = regs[l / 8];
        Z8::permute2(z, z, pulp::cast([(l % 8) as u64; 8]))
    }
    #[inline(always)]
    fn from_lanes(s: V4, lanes: &[f64]) -> Z8 {
        <Z8 as crate::simd::Eight>::from_array(s, lanes.try_into().expect("8 lanes"))
    }
    #[inline(always)]
    fn write_lanes(self, out: &mut [f64]) {
        out.copy_from_slice(&crate::simd::Eight::to_array(self));
    }
    #[inline(always)]
    fn non_finite(self) -> K8 {
        crate::simd::Eight::non_finite(self)
    }
    #[inline(always)]
    fn any(m: K8) -> bool {
        <Z8 as crate::simd::Eight>::any(m)
    }
    #[inline(always)]
    fn bits(m: K8) -> u32 {
        (0..8).fold(0, |b, l| {
            b | u32::from(<Z8 as crate::simd::Eight>::get(m, l)) << l
        })
    }
    #[cfg(test)]
    fn get(m: K8, l: usize) -> bool {
        <Z8 as crate::simd::Eight>::get(m, l)
    }
    #[inline(always)]
    fn set(m: &mut K8, l: usize, flag: bool) {
        <Z8 as crate::simd::Eight>::set(m, l, flag);
    }
}

/// An AVX2 neighbour permutation of `R` four-lane registers (module docs). Between the body's
/// ends it is the shift across two registers; in the registers that hold an end, the same few
/// instructions whatever the body, their lanes chosen by the masks and index vectors here, so
/// that the loop has no branch and reads no register by a runtime index:
///
/// * `next`, the last register: the first register's lane 0 blended into its lane 0 (the
///   ring's wrap; no lane for any other body, or for one register), then one `vpermps` that gives
///   each lane its neighbour, itself (padding, the `open` head) or the wrapped head;
/// * `prev`, one register: one `vpermps`;
/// * `prev`, more: the first register's shift takes as the register before it the last one with
///   the tail's lane in lane 3 (a `vpermps`), and the last register's shift has its padding
///   lanes blended back to their own values.
#[derive(Clone, Copy)]
pub(crate) struct Shift<const R: usize, const NEXT: bool> {
    /// `next`: the last register's lanes that take the first register's (the ring's head);
    /// `prev`: the last register's lanes that keep their own value (padding).
    blend: __m256d,
    /// The `vpermps` lanes: `next`, of the last register after the blend; `prev`, of the one
    /// register, or of the last register for the first one's lane 3.
    index: __m256i,
}

impl Register for Y4 {
    const W: usize = 4;
    type Stencil<const R: usize, const NEXT: bool> = Shift<R, NEXT>;
    fn stencil<const R: usize, const NEXT: bool>(
        to: &[u64; MAX_NODES],
        n: usize,
    ) -> Shift<R, NEXT> {
        let to = |g: usize| to[g] as usize;
        let last = 4 * (R - 1);
        let mask = |lanes: [bool; 4]| pulp::cast(lanes.map(|b| if b { u64::MAX } else { 0u64 }));
        // The lane of `have` (the global lanes a `vpermps` permutes) that holds global lane `g`.
        let pick = |have: [usize; 4], g: usize| {
            have.iter()
                .position(|&h| h == g)
                .expect("a neighbour the AVX2 stencil cannot bring")
        };
        let shifted = |g: usize, from: usize| {
            assert_eq!(to(g), if g < n { from } else { g }, "lane {g}: not a shift");
        };
        if NEXT {
            (0..last).for_each(|g| shifted(g, g + 1));
            // The ring's tail takes the head, global lane 0: it comes in as the last register's
            // lane 0, which no lane of that register takes (its own lane 0 goes to the register
            // before; an `open` head there takes itself, but then nothing wraps).
            let wraps = R > 1 && (last..last + 4).any(|g| to(g) == 0);
            let have = std::array::from_fn(|j| if j == 0 && wraps { 0 } else { last + j });
            Shift {
                blend: mask([wraps, false, false, false]),
                index: Y4::index(std::array::from_fn(|l| pick(have, to(last + l)))),
            }
        } else if R == 1 {
            Shift {
                blend: mask([false; 4]),
                index: Y4::index(std::array::from_fn(|l| pick([0, 1, 2, 3], to(l)))),
            }
        } else {
            // Lane 0 takes the tail, which is in the last register.
            let tail = to(0);
            assert!((last..n).contains(&tail), "the head's prev is not the tail");
            (1..last + 4).for_each(|g| shifted(g, g - 1));
            Shift {
                blend: mask(std::array::from_fn(|l| last + l >= n)),
                index: Y4::index([tail - last; 4]),
            }
        }
    }
    #[inline(always)]
    fn permute<const R: usize, const NEXT: bool>(regs: &[Y4; R], p: &Shift<R, NEXT>) -> [Y4; R] {
        let blend = Y4M::from_pattern(regs[0].ctx(), p.blend);
        let last = R - 1;
        let mut out = *regs;
        if NEXT {
            for r in 0..last {
                out[r] = Y4::down(regs[r], regs[r + 1]);
            }
            out[last] = Y4::select(blend, regs[0], regs[last]).permute(p.index);
        } else if R == 1 {
            out[0] = regs[0].permute(p.index);
        } else {
            out[0] = Y4::up(regs[last].permute(p.index), regs[0]);
            for r in 1..R {
                out[r] = Y4::up(regs[r - 1], regs[r]);
            }
            out[last] = Y4::select(blend, regs[last], out[last]);
        }
        out
    }
    #[inline(always)]
    fn broadcast<const R: usize>(regs: &[Y4; R], l: usize) -> Y4 {
        regs[l / 4].permute(Y4::index([l % 4; 4]))
    }
    #[inline(always)]
    fn from_lanes(s: V3, lanes: &[f64]) -> Y4 {
        Y4::from_lanes(s, lanes.try_into().expect("4 lanes"))
    }
    #[inline(always)]
    fn write_lanes(self, out: &mut [f64]) {
        out.copy_from_slice(&self.to_lanes());
    }
    #[inline(always)]
    fn non_finite(self) -> Y4M {
        Y4::non_finite(self)
    }
    #[inline(always)]
    fn any(m: Y4M) -> bool {
        m.any()
    }
    #[inline(always)]
    fn bits(m: Y4M) -> u32 {
        m.bits()
    }
    // (`Y4::stick`, `Y4::turn`, `Y4::keep_or`: the same operations in fewer instructions or
    // fewer registers.)
    #[inline(always)]
    fn or_neg_zero(m: Y4M, t: Y4, off: Y4) -> Y4 {
        Y4::keep_or(m, t, off)
    }
    #[inline(always)]
    fn stick(_: Y4, _: Y4M, way: Y4, raw: Y4) -> Y4 {
        Y4::stick(way, raw)
    }
    #[inline(always)]
    fn turn(s: V3, p: Phasor<f64>, r: Turn<f64>) -> Phasor<f64> {
        Y4::turn(s, p, r)
    }
    #[inline(always)]
    fn friction(band: &Band<Y4>, v: Y4, rest: Y4M, f: Y4) -> Held<Y4> {
        let (a, held, breaking, way) = Y4::friction(band, v, rest, f);
        Held {
            a,
            held,
            breaking,
            way,
        }
    }
    #[cfg(test)]
    fn get(m: Y4M, l: usize) -> bool {
        m.bits() >> l & 1 == 1
    }
    #[inline(always)]
    fn set(m: &mut Y4M, l: usize, flag: bool) {
        m.set(l, flag);
    }
}

/// A body's rows in lanes (but the movement counts, which the loop keeps in memory: they
/// change on few steps, and three more registers live across the loop spilled the others).
/// The loop carries only `x` and `ẋ` from step to step; the ledgers take the steps' terms
/// ([`Terms`]) a block of steps at a time ([`fold`]).
#[derive(Clone, Copy)]
struct Body<Z, const R: usize> {
    x: Pair<Z, R>,
    v: Pair<Z, R>,
    friction: Pair<Z, R>,
    viscous: Pair<Z, R>,
    muscle: Pair<Z, R>,
    drive: Pair<Z, R>,
}

/// What one step adds to each ledger: `friction` and `muscle` are subtracted, `viscous` and
/// `drive` added (`kernel::step`'s operations). One drive's term is one register (lane `l`:
/// the sum of the registers' products, of which all but the driven node's are `±0`, so the sum
/// is that product and the ledger gets the kernel's bits, [`fold_driven`]); the fields a loop
/// does not use are never written.
#[derive(Clone, Copy)]
struct Terms<Z, const R: usize> {
    friction: Pair<Z, R>,
    viscous: Pair<Z, R>,
    muscle: Pair<Z, R>,
    drive: Pair<Z, R>,
}

/// Steps whose ledger terms wait in the buffer before they are added (a power of two).
///
/// The loop writes each step's terms to the buffer and adds them to the ledgers every `TERMS`
/// steps, in step order (the same sums, to the bit), instead of carrying the ledgers as
/// accumulators: those were thirteen more loop-carried registers of the sixteen, so the
/// ledgers, and often `x` and `ẋ`, went through the stack at every step, and since a ledger
/// was only taken on a step that did not diverge LLVM sank its terms past the step's tests,
/// which kept the forces, damper forces and old velocities live across them.
const TERMS: usize = 16;

/// The first `k` terms of `buf` added to `body`'s ledgers, in order.
#[inline(always)]
fn fold<Z: Register, const R: usize, const MUSCLES: u8, const DRIVES: u8>(
    body: &mut Body<Z, R>,
    buf: &[Terms<Z, R>; TERMS],
    k: usize,
) {
    let (mut friction, mut viscous, mut muscle, mut drive) =
        (body.friction, body.viscous, body.muscle, body.drive);
    for t in &buf[..k] {
        friction = friction - t.friction;
        viscous = viscous + t.viscous;
        if MUSCLES == muscles::FEEDBACK {
            muscle = muscle - t.muscle;
        }
        match DRIVES {
            drives::NONE => {}
            drives::ONE => drive.0[0] = drive.0[0] + t.drive.0[0],
            _ => drive = drive + t.drive,
        }
    }
    (body.friction, body.viscous, body.muscle, body.drive) = (friction, viscous, muscle, drive);
}

/// Which lanes are driven, as masks.
#[derive(Clone, Copy)]
struct Nodes<Z: Lane, const R: usize> {
    /// Lanes driven by at least one drive.
    driven: Flags<Z, R>,
    /// `+0` on the driven lanes, `-0` on the others ([`Register::or_neg_zero`]).
    off: Pair<Z, R>,
}

/// The per-lane coefficients, broadcast, and the topology's special lanes.
#[derive(Clone, Copy)]
struct Broadcast<Z: Register, const R: usize> {
    s: Z::Ctx,
    h: Pair<Z, R>,
    two_zeta: Pair<Z, R>,
    neg_beta: Pair<Z, R>,
    limit: Pair<Z, R>,
    half: Pair<Z, R>,
    band: Band<Pair<Z, R>>,
    stick: bool,
    /// `ring-passive-link`: the segments with a muscle (every lane but the link's).
    muscled: Option<Flags<Z, R>>,
    /// `rigid`: the pair's lanes (0 and `N - 1`) and the tail's lane in the last register.
    pair: Option<(Flags<Z, R>, usize)>,
}

/// What one step gives.
struct Stepped<Z: Register, const R: usize> {
    /// The new state.
    x: Pair<Z, R>,
    v: Pair<Z, R>,
    /// What it adds to the ledgers.
    terms: Terms<Z, R>,
    /// Some lane breaks away from rest (the only ones that can start a movement).
    breaks: bool,
    /// The new state has a non-finite entry.
    suspect: bool,
}

/// The CPU's registers for this path.
#[derive(Debug, Clone, Copy)]
enum Cpu {
    Avx512(V4),
    Avx2(V3),
}

/// The most nodes the AVX2 path takes (four registers): from 17 on, the long path (blocks in
/// memory, `src/long.rs`) is faster than registers that spill.
pub(crate) const MAX_NODES_AVX2: usize = 16;

/// The compact path for one body's shape, if it applies on this CPU.
#[derive(Debug, Clone)]
pub(crate) struct Compact {
    cpu: Cpu,
    n: usize,
    /// `ring-passive-link`, `rigid`.
    passive_link: bool,
    rigid: bool,
    /// Bit `i`: node `i` is pinned; is driven; is driven by each drive.
    pinned: u32,
    driven: u32,
    drives: Vec<u32>,
    /// Lane permutations: the lane each lane takes.
    next: [u64; MAX_NODES],
    prev: [u64; MAX_NODES],
}

/// How many drives a body has, as the loop's constant: none (a loop without them), one (its
/// clock in registers, [`One`]), or any number (the [`Clock`]'s vectors).
mod drives {
    pub const NONE: u8 = 0;
    pub const ONE: u8 = 1;
    pub const MANY: u8 = 2;
}

/// Why a compact run returned.
pub(crate) enum Ended {
    /// At the target (its rest noted in the tally).
    Reached,
    /// At rest, with stopping at rest asked for.
    AtRest,
    /// The next state would not be finite.
    Diverged(crate::Divergence),
}

/// The arguments of [`Compact::run`].
struct Job<'a> {
    compact: &'a Compact,
    k: &'a Coefficients<f64>,
    rows: &'a mut Rows<f64>,
    origin: f64,
    steps: &'a mut u64,
    target: u64,
    stop_at_rest: bool,
    tally: &'a mut Tally,
    clock: &'a mut Clock,
}

/// [`run_in`] on `R` registers, as a function object whose call is inlined into
/// `vectorize`'s function for the register's instructions (a closure's body was not, and
/// every intrinsic became a call).
struct Run<
    'a,
    Z: Register,
    const R: usize,
    const EULER: bool,
    const MUSCLES: u8,
    const DRIVES: u8,
    const DR: usize,
>(Job<'a>, Z::Ctx);

impl<
    Z: Register,
    const R: usize,
    const EULER: bool,
    const MUSCLES: u8,
    const DRIVES: u8,
    const DR: usize,
> pulp::NullaryFnOnce for Run<'_, Z, R, EULER, MUSCLES, DRIVES, DR>
{
    type Output = Ended;
    #[inline(always)]
    fn call(self) -> Ended {
        run_in::<Z, R, EULER, MUSCLES, DRIVES, DR>(self.0, self.1)
    }
}

impl Compact {
    /// The compact path for `shape`, if this CPU has one for it: with AVX-512, a `ring` or
    /// `open` body of 2–32 nodes; with AVX2 only, any body of 2–16 nodes.
    pub fn new(shape: &Shape) -> Option<Compact> {
        let cpu = if let Some(v4) = V4::try_new() {
            // The AVX-512 registers take the two topologies whose bits were compared with the
            // generic kernel on an AVX-512 CPU; the others take the generic kernel there (the
            // long path from 17 nodes) until they have been.
            if shape.rigid || shape.passive_link || shape.n > MAX_NODES {
                return None;
            }
            Cpu::Avx512(v4)
        } else {
            let v3 = V3::try_new()?;
            if shape.n > MAX_NODES_AVX2 {
                return None;
            }
            Cpu::Avx2(v3)
        };
        let bits = |flags: &mut dyn Iterator<Item = usize>| flags.fold(0u32, |b, i| b | 1 << i);
        let n = shape.n;
        let lanes = |f: &dyn Fn(usize) -> usize| -> [u64; MAX_NODES] {
            std::array::from_fn(|i| if i < n { f(i) as u64 } else { i as u64 })
        };
        let ring = shape.ring;
        Some(Compact {
            cpu,
            n,
            passive_link: shape.passive_link,
            rigid: shape.rigid,
            pinned: bits(&mut (0..n).filter(|&i| shape.pinned[i])),
            driven: bits(&mut (0..n).filter(|&i| shape.driven[i])),
            drives: shape
                .drive_nodes
                .iter()
                .map(|nodes| bits(&mut nodes.iter().copied()))
                .collect(),
            next: lanes(&|i| {
                if i + 1 < n {
                    i + 1
                } else if ring {
                    0
                } else {
                    i
                }
            }),
            prev: lanes(&|i| if i == 0 { n - 1 } else { i - 1 }),
        })
    }

    /// The registers this path uses, for the tests' report ("AVX-512" or "AVX2").
    #[cfg(test)]
    pub fn registers(&self) -> &'static str {
        match self.cpu {
            Cpu::Avx512(_) => "AVX-512",
            Cpu::Avx2(_) => "AVX2",
        }
    }

    /// Steps `rows` (state and counts at time `t0 + steps·h`) until `target` steps, or rest
    /// with `stop_at_rest`, or divergence, noting rest in `tally` as the generic path does.
    /// `rows`, `steps` and the drives' `clock` are left at the last state taken.
    #[allow(clippy::too_many_arguments)]
    pub fn run<const EULER: bool, const MUSCLES: u8>(
        &self,
        k: &Coefficients<f64>,
        rows: &mut Rows<f64>,
        origin: f64,
        steps: &mut u64,
        target: u64,
        stop_at_rest: bool,
        tally: &mut Tally,
        clock: &mut Clock,
    ) -> Ended {
        let w = match self.cpu {
            Cpu::Avx512(_) => Z8::W,
            Cpu::Avx2(_) => Y4::W,
        };
        let drives = match self.drives.len() {
            0 => drives::NONE,
            // (Else the clock's loop, which keeps the ledger lane by lane.)
            1 if one_drive_folds(self.driven, w, &rows.ledger.drive) => drives::ONE,
            _ => drives::MANY,
        };
        // One drive whose nodes are all in the first register (the resonance experiments'
        // tail, node 0): a loop that drives that register alone.
        let first = self.driven >> w == 0;
        let job = Job {
            compact: self,
            k,
            rows,
            origin,
            steps,
            target,
            stop_at_rest,
            tally,
            clock,
        };
        macro_rules! registers {
            ($token:expr, $z:ty, $w:expr) => {{
                let s = $token;
                // (`$dr`: the registers that hold the driven nodes, the first `$dr`.)
                macro_rules! with {
                    ($r:expr, $d:expr, $dr:expr) => {
                        s.vectorize(Run::<'_, $z, $r, EULER, MUSCLES, { $d }, { $dr }>(job, s))
                    };
                }
                match (self.n.div_ceil($w), drives, first) {
                    (1, drives::NONE, _) => with!(1, drives::NONE, 0),
                    (2, drives::NONE, _) => with!(2, drives::NONE, 0),
                    (3, drives::NONE, _) => with!(3, drives::NONE, 0),
                    (_, drives::NONE, _) => with!(4, drives::NONE, 0),
                    (1, drives::ONE, _) => with!(1, drives::ONE, 1),
                    (2, drives::ONE, true) => with!(2, drives::ONE, 1),
                    (3, drives::ONE, true) => with!(3, drives::ONE, 1),
                    (_, drives::ONE, true) => with!(4, drives::ONE, 1),
                    (2, drives::ONE, false) => with!(2, drives::ONE, 2),
                    (3, drives::ONE, false) => with!(3, drives::ONE, 3),
                    (_, drives::ONE, false) => with!(4, drives::ONE, 4),
                    (1, _, _) => with!(1, drives::MANY, 1),
                    (2, _, _) => with!(2, drives::MANY, 2),
                    (3, _, _) => with!(3, drives::MANY, 3),
                    (_, _, _) => with!(4, drives::MANY, 4),
                }
            }};
        }
        match self.cpu {
            Cpu::Avx512(v4) => registers!(v4, Z8, 8),
            Cpu::Avx2(v3) => registers!(v3, Y4, 4),
        }
    }
}

/// [`Compact::run`] on `R` registers of type `Z`.
#[inline(always)]
fn run_in<
    Z: Register,
    const R: usize,
    const EULER: bool,
    const MUSCLES: u8,
    const DRIVES: u8,
    const DR: usize,
>(
    job: Job<'_>,
    s: Z::Ctx,
) -> Ended {
    let Job {
        compact,
        k,
        rows,
        origin,
        steps,
        target,
        stop_at_rest,
        tally,
        clock,
    } = job;
    let n = compact.n;
    let load = |xs: &[f64]| Pair::<Z, R>::load(s, xs);
    let mut body = Body {
        x: load(&rows.x),
        v: load(&rows.v),
        friction: load(&rows.ledger.friction),
        viscous: load(&rows.ledger.viscous),
        muscle: load(&rows.ledger.muscle),
        drive: if DRIVES == drives::ONE {
            load(&fold_driven(compact.driven, Z::W, &rows.ledger.drive)[..n])
        } else {
            load(&rows.ledger.drive)
        },
    };
    let driven = Flags::<Z, R>::from_bits(s, compact.driven);
    let nodes = Nodes {
        driven,
        // (Opaque to LLVM, which would otherwise turn `Y4::keep_or`'s `and` and `or`, each
        // with an operand from memory, back into a blend of a mask and a `-0` in registers.)
        off: std::hint::black_box(Pair::select(
            driven,
            Pair::splat(s, 0.0),
            Pair::splat(s, -0.0),
        )),
    };
    let drive_lanes: Vec<Flags<Z, R>> = compact
        .drives
        .iter()
        .map(|&bits| Flags::<Z, R>::from_bits(s, bits))
        .collect();
    let zero = Pair::<Z, R>::splat(s, 0.0);
    if DRIVES == drives::MANY {
        clock.at(*steps);
    }
    // One drive: its clock by value, which the loop keeps in registers.
    let mut one = if DRIVES == drives::ONE {
        clock.one(*steps)
    } else {
        One::IDLE
    };
    // What the AVX2 stick rule (`Y4::stick`) relies on, and a validated model gives
    // (`Band::of`, `γ_ks ≤ 1`; `dt > 0`): a lane breaking away from rest accelerates the way
    // its force points.
    assert!(
        !k.stick
            || (k.h > 0.0
                && -k.band.neg_forward_kinetic <= k.band.forward_static
                && k.band.backward_kinetic <= -k.band.neg_backward_static),
        "a friction band whose kinetic friction exceeds its static limit"
    );
    let c = Broadcast {
        s,
        h: Pair::splat(s, k.h),
        two_zeta: Pair::splat(s, k.two_zeta),
        neg_beta: Pair::splat(s, k.neg_beta),
        limit: Pair::splat(s, k.limit),
        half: Pair::splat(s, 0.5),
        band: pinned_band(s, &k.band, compact.pinned, n),
        stick: k.stick,
        muscled: compact
            .passive_link
            .then(|| !Flags::from_bits(s, 1 << (n - 1))),
        pair: compact.rigid.then(|| {
            // The tail is in the last register (`R = ⌈N / W⌉`).
            assert_eq!((n - 1) / Z::W, R - 1, "the tail outside the last register");
            (Flags::from_bits(s, 1 | 1 << (n - 1)), (n - 1) % Z::W)
        }),
    };
    let (next, prev) = (
        Z::stencil::<R, true>(&compact.next, n),
        Z::stencil::<R, false>(&compact.prev, n),
    );
    // The counters live in registers over the loop and go back to the tally at the end.
    let start = *steps;
    let mut step_count = start;
    let mut rest_since = tally.rest_since;
    let time = |steps: u64| origin + steps as f64 * k.h;
    // `Tally::note_rest`, on the local copy (the time is only formed when it is kept).
    let note = |rest_since: &mut Option<f64>, steps: u64, at_rest: bool| {
        if !at_rest {
            *rest_since = None;
        } else if rest_since.is_none() {
            *rest_since = Some(time(steps));
        }
    };
    // The movement counts, in memory (`Body`'s docs), `+ 1` on a start as the kernel counts.
    let mut movements = [0.0; MAX_NODES];
    movements[..n].copy_from_slice(&rows.movements);
    // The ledger terms of the last `k` steps taken, not yet in the ledgers ([`TERMS`]).
    let mut buf = [Terms {
        friction: zero,
        viscous: zero,
        muscle: zero,
        drive: zero,
    }; TERMS];
    // Blocks of at most `TERMS` steps, each ending where a drive's anchor is next (its libm
    // call clobbers every vector register; out of the loop of steps, it does not make LLVM
    // keep the state on the stack across the steps); then the block's terms into the
    // ledgers, and the anchor.
    let ended = loop {
        let mut k = 0;
        let mut anchor = false;
        let ended = loop {
            if step_count >= target {
                // The rest test of the state reached: a sliding node settles it; else a pass
                // whose step is thrown away.
                // (A pinned node's velocity is 0.)
                let sliding = body.v.ne(zero).any();
                let at_rest = !sliding
                    && forces::<Z, R, MUSCLES, DRIVES, DR>(
                        &c,
                        &next,
                        &prev,
                        drive_at::<Z, R, DRIVES, DR>(s, &nodes, &drive_lanes, &one, clock),
                        &body,
                    )
                    .at_rest;
                note(&mut rest_since, step_count, at_rest);
                break Some(if stop_at_rest && at_rest {
                    Ended::AtRest
                } else {
                    Ended::Reached
                });
            }
            let drive = drive_at::<Z, R, DRIVES, DR>(s, &nodes, &drive_lanes, &one, clock);
            let forces = forces::<Z, R, MUSCLES, DRIVES, DR>(&c, &next, &prev, drive, &body);
            note(&mut rest_since, step_count, forces.at_rest);
            if stop_at_rest && forces.at_rest {
                break Some(Ended::AtRest);
            }
            let stepped = step::<Z, R, EULER, MUSCLES, DRIVES, DR>(&c, &next, drive, &body, forces);
            // The step's terms into the buffer now, before the tests (they are the ledgers' only
            // if the step is taken: `k += 1` below), so that they are computed where the values
            // they need are, not sunk past the tests.
            let (slot, t) = (&mut buf[k % TERMS], &stepped.terms);
            slot.friction = t.friction;
            slot.viscous = t.viscous;
            if MUSCLES == muscles::FEEDBACK {
                slot.muscle = t.muscle;
            }
            match DRIVES {
                drives::NONE => {}
                drives::ONE => slot.drive.0[0] = t.drive.0[0],
                _ => slot.drive = t.drive,
            }
            if stepped.suspect {
                let (x, v) = (stepped.x.lanes(), stepped.v.lanes());
                // Dated by the state that is not finite, one step on.
                let t = time(step_count + 1);
                if let Some(d) = first_non_finite(t, &x[..n], &v[..n]) {
                    break Some(Ended::Diverged(d));
                }
            }
            let v = body.v;
            (body.x, body.v) = (stepped.x, stepped.v);
            k += 1;
            // Starts are rare: looked for only on a step with a lane that breaks away.
            if stepped.breaks {
                count_starts(&mut movements, stepped.v.and_ne(v.eq(zero), zero).bits());
            }
            step_count += 1;
            match DRIVES {
                drives::NONE => {}
                drives::ONE => {
                    if one.anchor_next() {
                        anchor = true;
                        break None;
                    }
                    one.turn_by(
                        #[inline(always)]
                        |p, r| Z::turn(s, p, r),
                    );
                }
                _ => {
                    if clock.anchor_next() {
                        anchor = true;
                        break None;
                    }
                    clock.turn();
                }
            }
            if k == TERMS {
                break None;
            }
        };
        fold::<Z, R, MUSCLES, DRIVES>(&mut body, &buf, k);
        if let Some(ended) = ended {
            break ended;
        }
        if anchor {
            match DRIVES {
                drives::NONE => {}
                drives::ONE => one.step_by(
                    #[inline(always)]
                    |p, r| Z::turn(s, p, r),
                ),
                _ => clock.step(),
            }
        }
    };
    if DRIVES == drives::ONE {
        clock.set_one(&one);
    }
    *steps = step_count;
    tally.steps += step_count - start;
    tally.rest_since = rest_since;
    body.x.store(&mut rows.x);
    body.v.store(&mut rows.v);
    rows.movements.copy_from_slice(&movements[..n]);
    body.friction.store(&mut rows.ledger.friction);
    body.viscous.store(&mut rows.ledger.viscous);
    body.muscle.store(&mut rows.ledger.muscle);
    if DRIVES == drives::ONE {
        let folded = body.drive.lanes();
        for (i, d) in rows.ledger.drive.iter_mut().enumerate() {
            if compact.driven >> i & 1 == 1 {
                *d = folded[i % Z::W];
            }
        }
    } else {
        body.drive.store(&mut rows.ledger.drive);
    }
    ended
}

/// The drive ledger of a body of one drive as the loop keeps it: the driven nodes' (bits of
/// `driven`) in the lanes of one register of `w` lanes, node `i` in lane `i % w`, which no other
/// driven node shares ([`one_drive_folds`]); `+0` elsewhere. Three registers of which all but a
/// lane or two stay `+0` become one.
fn fold_driven(driven: u32, w: usize, ledger: &[f64]) -> [f64; MAX_NODES] {
    let mut folded = [0.0; MAX_NODES];
    for (i, &d) in ledger.iter().enumerate() {
        if driven >> i & 1 == 1 {
            folded[i % w] = d;
        }
    }
    folded
}

/// Whether the loop of one drive can keep its ledger folded ([`fold_driven`]): no two driven
/// nodes in the same lane of their registers, and no driven node's entry `-0` (a `±0` term
/// added to it would make it `+0`, where the kernel's `-0 + -0` keeps it; it starts `+0` and a
/// sum is `-0` only when both terms are, so this never happens in a run from a `State`).
fn one_drive_folds(driven: u32, w: usize, ledger: &[f64]) -> bool {
    let mut lanes = 0u32;
    for (i, &d) in ledger.iter().enumerate() {
        if driven >> i & 1 == 1 {
            if lanes >> (i % w) & 1 == 1 || (d == 0.0 && d.is_sign_negative()) {
                return false;
            }
            lanes |= 1 << (i % w);
        }
    }
    true
}

/// One more movement on each node whose bit `started` has (a scalar `+ 1` in memory per set bit).
/// Inlined, not a call: a call inside the loop clobbers every vector register, and LLVM then
/// kept the state's registers on the stack across the loop's back edge, which put a
/// store-to-load forwarding on the loop-carried chain of `x` and `ẋ` of every step.
#[inline(always)]
fn count_starts(movements: &mut [f64; MAX_NODES], mut started: u32) {
    while started != 0 {
        if let Some(m) = movements.get_mut(started.trailing_zeros() as usize) {
            *m += 1.0;
        }
        started &= started - 1;
    }
}

/// The friction band on every lane: `band`, but on the pinned lanes (bits of `pinned`) static
/// limits of `±∞`, which hold a node at rest whatever its force.
#[inline(always)]
fn pinned_band<Z: Register, const R: usize>(
    s: Z::Ctx,
    band: &Band<f64>,
    pinned: u32,
    n: usize,
) -> Band<Pair<Z, R>> {
    let lanes = |pin: f64, free: f64| -> Pair<Z, R> {
        let values: Vec<f64> = (0..n)
            .map(|i| if pinned >> i & 1 == 1 { pin } else { free })
            .collect();
        Pair::load(s, &values)
    };
    Band {
        forward_static: lanes(f64::INFINITY, band.forward_static),
        neg_backward_static: lanes(f64::NEG_INFINITY, band.neg_backward_static),
        neg_forward_kinetic: Pair::splat(s, band.neg_forward_kinetic),
        backward_kinetic: Pair::splat(s, band.backward_kinetic),
    }
}

/// The drive force on every lane at the step of `one` (one drive) or of `clock` (more), and
/// `-0` on the undriven lanes, so that the step adds it to every lane's force without a select
/// (`F + -0` is `F`, a `-0` force included; a select kept the driven lanes' masks live). A
/// function, not a closure, so that it is compiled inside the vectorised function.
#[inline(always)]
fn drive_at<Z: Register, const R: usize, const DRIVES: u8, const DR: usize>(
    s: Z::Ctx,
    nodes: &Nodes<Z, R>,
    lanes: &[Flags<Z, R>],
    one: &One,
    clock: &Clock,
) -> Pair<Z, R> {
    // (The registers after the first `DR` are never read.)
    let on = |f: Pair<Z, R>| {
        let mut out = f;
        for r in 0..DR {
            out.0[r] = Z::or_neg_zero(nodes.driven.0[r], f.0[r], nodes.off.0[r]);
        }
        out
    };
    match DRIVES {
        drives::NONE => Pair::<Z, R>::splat(s, -0.0),
        // The kernel's sum of one drive, from +0 (`+0 + -0` is `+0`), on the driven lanes.
        drives::ONE => on(Pair::splat(s, 0.0 + one.phasor.cos)),
        _ => on(drive_forces(s, lanes, clock)),
    }
}

/// The drive force on every lane at the clock's step: each drive's value added, in the model's
/// order, on its nodes (`FixedStep::pass`). A function, not a closure, so that it is compiled
/// inside the vectorised function.
#[inline(always)]
fn drive_forces<Z: Register, const R: usize>(
    s: Z::Ctx,
    lanes: &[Flags<Z, R>],
    clock: &Clock,
) -> Pair<Z, R> {
    let mut f = Pair::<Z, R>::splat(s, 0.0);
    for (lanes, p) in lanes.iter().zip(clock.phasors()) {
        f = Pair::select(*lanes, f + Pair::splat(s, p.cos), f);
    }
    f
}

/// The first half of a step ([`step`]): the forces and the friction table, which say whether
/// the body is at rest, so that the loop's rest test comes before the rest of the step and the
/// friction table's masks die there.
struct Forces<Z: Register, const R: usize> {
    f: Pair<Z, R>,
    a: Pair<Z, R>,
    damper: Pair<Z, R>,
    u: Pair<Z, R>,
    rest: Flags<Z, R>,
    /// The friction table's [`Held::way`].
    way: Pair<Z, R>,
    /// Some lane breaks away from rest (only such a lane can start a movement).
    breaks: bool,
    at_rest: bool,
}

/// One step of the body in lanes, its first half ([`Forces`]; [`step`] does the rest):
/// `kernel::step`'s operations, lane by lane, the laws being `crate::laws`'s on `R` registers.
/// `drive` is the drive force on each lane (`-0` on the undriven ones, [`drive_at`]).
#[inline(always)]
fn forces<Z: Register, const R: usize, const MUSCLES: u8, const DRIVES: u8, const DR: usize>(
    c: &Broadcast<Z, R>,
    next: &Z::Stencil<R, true>,
    prev: &Z::Stencil<R, false>,
    drive: Pair<Z, R>,
    body: &Body<Z, R>,
) -> Forces<Z, R> {
    let zero = Pair::<Z, R>::splat(c.s, 0.0);
    let (x, v) = (body.x, body.v);
    // Segment j in lane j: tension, damper force and muscle tension (`kernel::segment`).
    let rate = v.permute(next) - v;
    let (mut tension, damper) = laws::segment(x.permute(next) - x, rate, c.two_zeta);
    let mut u = zero;
    if MUSCLES == muscles::FEEDBACK {
        u = laws::clamp(laws::feedback_command(c.neg_beta, rate), c.limit);
        if let Some(muscled) = c.muscled {
            // The passive link: no muscle, its tension left as it is (`+ 0` would turn a -0
            // into +0), `u = +0` for its ledger.
            u = Pair::select(muscled, u, zero);
            tension = Pair::select(muscled, tension + u, tension);
        } else {
            tension = tension + u;
        }
    }
    // Node i's force: T_i - T_{i-1}, the tail's previous segment being the link.
    let mut f = tension - tension.permute(prev);
    // Only driven nodes get the sum: the others add `-0`, which leaves any force as it is
    // (`+ 0` would turn a -0 into +0); the registers after the first `DR` have no driven node.
    for r in 0..DR {
        f.0[r] = f.0[r] + drive.0[r];
    }
    if let Some((lanes, tail)) = c.pair {
        // The rigid pair: both ends see the mean of their forces. The tail is read from the
        // last register, named at compile time: a register picked by a run-time index is read
        // from memory, which keeps every register of `f` there.
        let tail = Pair([Z::broadcast(&[f.0[R - 1]], tail); R]);
        f = Pair::select(lanes, c.half * (f.broadcast(0) + tail), f);
    }
    let rest = v.eq(zero);
    // (Pinned lanes: held, `ẍ = +0`, by their infinite band.)
    let (mut a, mut held, mut breaking, mut way) = (zero, rest, rest, zero);
    for r in 0..R {
        let band = Band {
            forward_static: c.band.forward_static.0[r],
            neg_backward_static: c.band.neg_backward_static.0[r],
            neg_forward_kinetic: c.band.neg_forward_kinetic.0[r],
            backward_kinetic: c.band.backward_kinetic.0[r],
        };
        let t = Z::friction(&band, v.0[r], rest.0[r], f.0[r]);
        (a.0[r], held.0[r], breaking.0[r], way.0[r]) = (t.a, t.held, t.breaking, t.way);
    }
    // At rest: every lane held (padding lanes are: no velocity, no force).
    let at_rest = held.all();
    // Starts are rare: the counts (in memory) are touched only on a step that has one.
    // (`laws::starts`. Only a lane breaking away can start: a held one's `ẋ'` is `+0`; so the
    // starts are looked for only on a step that has such a lane.)
    let breaks = breaking.any();
    Forces {
        f,
        a,
        damper,
        u,
        rest,
        way,
        breaks,
        at_rest,
    }
}

/// The rest of the step from its [`Forces`]: the new state and the ledgers' terms.
#[inline(always)]
fn step<
    Z: Register,
    const R: usize,
    const EULER: bool,
    const MUSCLES: u8,
    const DRIVES: u8,
    const DR: usize,
>(
    c: &Broadcast<Z, R>,
    next: &Z::Stencil<R, true>,
    drive: Pair<Z, R>,
    body: &Body<Z, R>,
    forces: Forces<Z, R>,
) -> Stepped<Z, R> {
    let zero = Pair::<Z, R>::splat(c.s, 0.0);
    let (x, v) = (body.x, body.v);
    let Forces {
        f,
        a,
        damper,
        u,
        rest,
        way,
        breaks,
        ..
    } = forces;
    let raw = v + c.h * a;
    // Without friction nothing stops a node (a loop-invariant branch).
    let v_new = if c.stick {
        Pair(each!(raw.0, |r| Z::stick(
            v.0[r], rest.0[r], way.0[r], raw.0[r]
        )))
    } else {
        raw
    };
    // What needs the old velocities and the forces, right after `ẋ'`, so that they are dead
    // for the rest of the step (fewer live registers): friction's impulse `ẋ' - ẋ - hF`
    // (`advance_node`) times the step's `ẋ + ẋ'`, with which every power is taken.
    let sum = v + v_new;
    let friction = ((v_new - v) - c.h * f) * sum;
    let x_new = x + c.h * if EULER { v } else { v_new };
    // As the kernel's probe: semi-implicit Euler's x' is finite only if ẋ' is. On the sum of
    // the registers (one test, not one per register): a false alarm (an overflow of finite
    // lanes) only sends the step to the exact test, `first_non_finite`.
    let suspect = if EULER {
        Z::any((x_new.sum_registers() + v_new.sum_registers()).non_finite())
    } else {
        Z::any(x_new.sum_registers().non_finite())
    };
    // Segment ledgers (`SegmentLedger::add`): rate = head's sum - tail's sum.
    let rate = sum.permute(next) - sum;
    let viscous = damper * rate;
    let muscle = if MUSCLES == muscles::FEEDBACK {
        u * rate
    } else {
        zero
    };
    // An undriven lane adds `-0 · sum = ±0` to its `+0`: it stays `+0`, as the kernel leaves
    // it (a sum that is not finite is never taken: the step is a divergence).
    let drive = match DRIVES {
        drives::NONE => zero,
        // One drive: every driven register's term summed into register 0 ([`fold_driven`]),
        // lane `l`'s in register order; one term is the driven node's, the others are `±0`, so
        // the sum is that term, which the ledger gets as the kernel adds it.
        drives::ONE => {
            let mut folded = zero;
            folded.0[0] = drive.0[0] * sum.0[0];
            for r in 1..DR {
                folded.0[0] = folded.0[0] + drive.0[r] * sum.0[r];
            }
            folded
        }
        _ => drive * sum,
    };
    Stepped {
        x: x_new,
        v: v_new,
        terms: Terms {
            friction,
            viscous,
            muscle,
            drive,
        },
        breaks,
        suspect,
    }
}

/// The compact path's registers as eight-lane types (one AVX-512 register, two AVX2 ones), for
/// the test that pits every lane type against the laws (`crate::laws`).
#[cfg(test)]
pub(crate) type OneRegister = Pair<Z8, 1>;
#[cfg(test)]
pub(crate) type TwoRegisters = Pair<Y4, 2>;

#[cfg(test)]
macro_rules! eight_lanes {
    ($ty:ty, $z:ty, $token:ty, $r:expr) => {
        impl crate::simd::Eight for $ty {
            fn available() -> Option<$token> {
                <$token>::try_new()
            }
            fn from_array(s: $token, lanes: [f64; 8]) -> Self {
                Pair::load(s, &lanes)
            }
            fn to_array(self) -> [f64; 8] {
                self.lanes()[..8].try_into().expect("8 lanes")
            }
            fn is_nan(self) -> Flags<$z, $r> {
                self.ne(self)
            }
            fn non_finite(self) -> Flags<$z, $r> {
                Pair::non_finite(self)
            }
            fn any(m: Flags<$z, $r>) -> bool {
                m.any()
            }
            fn get(m: Flags<$z, $r>, l: usize) -> bool {
                let w = <$z as Register>::W;
                <$z as Register>::get(m.0[l / w], l % w)
            }
            fn set(m: &mut Flags<$z, $r>, l: usize, flag: bool) {
                let w = <$z as Register>::W;
                <$z as Register>::set(&mut m.0[l / w], l % w, flag);
            }
            fn vectorize<T>(s: $token, f: impl FnOnce() -> T) -> T {
                s.vectorize(f)
            }
        }
    };
}
#[cfg(test)]
eight_lanes!(OneRegister, Z8, V4, 1);
#[cfg(test)]
eight_lanes!(TwoRegisters, Y4, V3, 2);
