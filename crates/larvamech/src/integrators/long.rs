//! One long body with its nodes vectorised across eight-lane registers (AVX2's `Y8`, a pair of
//! `ymm`; AVX-512's `Z8`, one `zmm`, once it has run on such a machine): the fixed step of
//! `src/kernel.rs` for a body the compact path (`src/compact.rs`, up to 32 nodes in registers)
//! does not take — any topology (`ring`, `ring-passive-link`, `rigid`, `open`), from
//! [`MIN_NODES`] nodes on, passive or under strain-rate feedback, with any pinned nodes and any
//! drives.
//!
//! **Layout.** Node `i` is lane `i % 8` of block `i / 8` of `B = ⌈N / 8⌉` blocks, one aligned
//! `zmm` row entry each ([`Rows<Z8>`](super::kernel::Rows), two sets swapped by reference as in
//! the batch); segment `j` (from node `j` to node `j + 1`, the ring's link being `N - 1`) is lane
//! `j % 8` of block `j / 8` of the segment rows. Padding lanes `N..8B` are held by a friction band
//! of `±∞` (as a pinned node: `ẍ = +0`, never sliding) and point at themselves.
//!
//! **One pass over the blocks.** Block `b`'s right neighbours are one `valignq` of blocks `b` and
//! `b + 1` (the last block's are one lane permutation with the first block: the ring's head sees
//! the tail, an `open` or `rigid` head itself), so segment `j`'s tension is in lane `j`; node
//! `i`'s force `T_i - T_{i-1}` takes its left tension by another `valignq` with the previous
//! block's tensions, carried in a register (block 0's carry holds the ring's link tension, formed
//! first as the kernel does, or `+0`). The segment ledgers need the step's `ẋ + ẋ'` of the node to
//! the right, so block `b`'s are written one block later. The ends: the link's tension (`+0`
//! unless `ring`; no muscle in `ring-passive-link`) is formed by the same law on `f64`, and the
//! `rigid` pair's shared force `½ (F_0 + F_{N-1})` is formed before the pass from the tensions of
//! segments `0` and `N - 2` and put into lanes 0 and `N - 1`, where the friction table sees it
//! (their velocities are equal, and so are their bands: pinning one pins both).
//!
//! Every lane does exactly the operations of [`kernel::step`](crate::kernel) on its node and
//! segment, in the same order, with the same laws (`crate::laws`): the results are the generic
//! kernel's to the bit (`integrators::fixed_step::tests` compares the two paths).

use super::compact::Ended;
use super::kernel::{Accumulators, Coefficients, In, Out, Rows, Shape, muscles};
use crate::laws::drive::{Clock, Phasor};
use crate::laws::{self, Band};
use crate::ledger::Tally;
use crate::model::first_non_finite;
use crate::simd::{Eight, F8, Lane};

/// What the pass needs of an eight-lane type beyond [`Eight`]: the lanes of two consecutive
/// blocks shifted by one (a node's right and left neighbours), and a lane permutation of two
/// registers (the last block's right neighbours, the ring's head seeing the tail).
pub(crate) trait Block: Eight {
    /// A permutation's index vector.
    type Index: Copy;
    /// The index vector of lanes `to` (0–7 the first register, 8–15 the second). The pass
    /// asks only for the last block's right neighbours: lane `l` takes lane `l + 1`, itself
    /// (`l`) or the first register's lane 0 (`W`), which is what lets AVX2 do it in a shift
    /// and two selects.
    fn index(s: Self::Ctx, to: [u64; W]) -> Self::Index;
    /// Lanes `1..8` of `lo`, then lane 0 of `hi`.
    fn right(lo: Self, hi: Self) -> Self;
    /// Lane 7 of `prev`, then lanes `0..7` of `cur`.
    fn left(prev: Self, cur: Self) -> Self;
    /// Lane `l` of the result is lane `index[l]` of `lo` followed by `hi`.
    fn permute2(lo: Self, hi: Self, index: Self::Index) -> Self;
}

/// The portable arrays (AVX2 and older, under `pulp`'s dispatch): plain lane moves, which the
/// compiler turns into shuffles.
impl Block for F8 {
    type Index = [u64; W];
    #[inline(always)]
    fn index(_: (), to: [u64; W]) -> [u64; W] {
        to
    }
    #[inline(always)]
    fn right(lo: F8, hi: F8) -> F8 {
        let mut out = [0.0; W];
        out[..W - 1].copy_from_slice(&lo.0[1..]);
        out[W - 1] = hi.0[0];
        F8(out)
    }
    #[inline(always)]
    fn left(prev: F8, cur: F8) -> F8 {
        let mut out = [0.0; W];
        out[0] = prev.0[W - 1];
        out[1..].copy_from_slice(&cur.0[..W - 1]);
        F8(out)
    }
    #[inline(always)]
    fn permute2(lo: F8, hi: F8, index: [u64; W]) -> F8 {
        let mut out = [0.0; W];
        for l in 0..W {
            let j = index[l] as usize;
            out[l] = if j < W { lo.0[j] } else { hi.0[j - W] };
        }
        F8(out)
    }
}

/// The last block's right neighbours on AVX2 ([`Block::index`]): the lanes that take their
/// own value (padding, and an `open` or `rigid` head) and the one that takes the first
/// block's lane 0 (the ring's head); every other lane its right neighbour.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Wrap {
    to_self: crate::simd::ymm::YM,
    to_first: crate::simd::ymm::YM,
}

/// AVX2 registers: two lane moves per register per shift.
#[cfg(target_arch = "x86_64")]
impl Block for crate::simd::ymm::Y8 {
    type Index = Wrap;
    fn index(s: pulp::x86::V3, to: [u64; W]) -> Wrap {
        let mut w = Wrap {
            to_self: Self::flag(s, false),
            to_first: Self::flag(s, false),
        };
        for (l, &j) in to.iter().enumerate() {
            assert!(j == l as u64 || j == l as u64 + 1 || j == W as u64);
            Self::set(&mut w.to_self, l, j == l as u64);
            Self::set(&mut w.to_first, l, j == W as u64);
        }
        w
    }
    #[inline(always)]
    fn right(lo: Self, hi: Self) -> Self {
        Self::right(lo, hi)
    }
    #[inline(always)]
    fn left(prev: Self, cur: Self) -> Self {
        Self::left(prev, cur)
    }
    /// The shift and two selects (nine instructions, on registers) rather than the lanes
    /// through memory (some thirty, and a store-to-load stall per permutation).
    #[inline(always)]
    fn permute2(lo: Self, hi: Self, w: Wrap) -> Self {
        let shifted = Self::select(w.to_self, lo, Self::right(lo, hi));
        Self::select(w.to_first, hi.first(), shifted)
    }
}

/// AVX-512 registers: one `valignq` per shift, one `vpermt2pd` per permutation.
#[cfg(target_arch = "x86_64")]
impl Block for crate::simd::zmm::Z8 {
    type Index = std::arch::x86_64::__m512i;
    #[inline(always)]
    fn index(_: pulp::x86::V4, to: [u64; W]) -> Self::Index {
        pulp::cast(to)
    }
    #[inline(always)]
    fn right(lo: Self, hi: Self) -> Self {
        Self::shift_in::<1>(lo, hi)
    }
    #[inline(always)]
    fn left(prev: Self, cur: Self) -> Self {
        Self::shift_in::<7>(prev, cur)
    }
    #[inline(always)]
    fn permute2(lo: Self, hi: Self, index: Self::Index) -> Self {
        Self::permute2(lo, hi, index)
    }
}

/// The fewest nodes this path takes (three blocks): below, its fixed cost per step (the link,
/// the last block's permutation, the rigid pair) is more than the scalar kernel's whole step
/// (N = 11 on AVX2: 86 ns against 63 ns, in one criterion run). The compact path's registers
/// take the shorter bodies (every topology up to 16 nodes on AVX2; `ring` and `open` up to 32
/// on AVX-512).
pub(crate) const MIN_NODES: usize = 17;

/// Lanes of a block.
const W: usize = 8;

/// The long-body path for one body's shape, if it applies on this CPU.
#[derive(Debug, Clone)]
pub(crate) struct Long {
    /// AVX-512 registers where the CPU has them; the portable arrays otherwise.
    #[cfg(target_arch = "x86_64")]
    v4: Option<pulp::x86::V4>,
    /// AVX2 registers where the CPU has them (and no AVX-512).
    #[cfg(target_arch = "x86_64")]
    v3: Option<pulp::x86::V3>,
    n: usize,
    ring: bool,
    passive_link: bool,
    rigid: bool,
    /// No drive: the pass without the drive forces.
    plain: bool,
    pinned: Vec<bool>,
    /// Per block, the lanes driven by at least one drive (bit `l`: lane `l`).
    driven: Vec<u8>,
    /// Per block and drive (`b * drives + d`), the lanes that drive moves.
    drive_lanes: Vec<u8>,
    drives: usize,
    /// The last block's right neighbours: lane `l` takes lane `right[l]` of the last block
    /// (0–7) or of the first (8–15).
    right: [u64; W],
}

/// What the pass needs besides the rows, for one run.
struct Consts<L: Block> {
    s: L::Ctx,
    n: usize,
    blocks: usize,
    passive_link: bool,
    rigid: bool,
    /// The scalar coefficients (for the link and the rigid pair).
    k: Coefficients<f64>,
    h: L,
    two_zeta: L,
    neg_beta: L,
    limit: L,
    neg_forward_kinetic: L,
    backward_kinetic: L,
    /// Per block, the static limits (`±∞` on pinned and padding lanes).
    forward_static: Vec<L>,
    neg_backward_static: Vec<L>,
    /// Per block, the driven lanes; per block and drive, that drive's lanes.
    driven: Vec<L::Mask>,
    drive_lanes: Vec<L::Mask>,
    drives: usize,
    right: L::Index,
    /// Last block: the lanes whose segment has a muscle (all but a passive link).
    muscled: L::Mask,
    /// Last block: the lane of a link that is not there (`open`, `rigid`), whose tension is
    /// `+0`.
    no_link: L::Mask,
    /// Last block: the lanes of nodes (not padding).
    real: L::Mask,
    /// The rigid pair's lane in the first block and in the last.
    pair_first: L::Mask,
    pair_last: L::Mask,
}

/// What a block leaves for its segment ledgers and its right neighbour. (Its damper forces and
/// muscle tensions wait in its entries of the new viscous and muscle rows, which its segment
/// ledgers overwrite one block later: carried in registers with the rest, they were spilled and
/// copied on the stack each block.)
#[derive(Clone, Copy)]
struct Seg<L> {
    /// Segment tensions (muscle included).
    t: L,
    /// Each node's `ẋ + ẋ'`.
    sum: L,
}

/// The per-block static limits of [`Consts`], cut to the block count as the rows are
/// ([`In::of`]), so that one bound covers them too.
struct Bands<'a, L> {
    forward_static: &'a [L],
    neg_backward_static: &'a [L],
}

/// Where a block is: the first, an interior one, the last.
const FIRST: u8 = 0;
const MID: u8 = 1;
const LAST: u8 = 2;

/// Lane `i` of a row of blocks.
#[inline(always)]
fn lane<L: Eight>(row: &[L], i: usize) -> f64 {
    row[i / W].to_array()[i % W]
}

/// The tension of a segment of strain `strain` and strain rate `rate`: its spring and damper
/// (Eq. 4) and, under feedback, its clamped muscle (Eq. 7), as `kernel::segment` forms them.
/// Returns the spring-and-damper tension, the damper's part and the muscle's (`+0` without).
#[inline(always)]
fn tension<L: Lane, const MUSCLES: u8>(
    strain: L,
    rate: L,
    two_zeta: L,
    neg_beta: L,
    limit: L,
) -> (L, L, L) {
    let (t, c) = laws::segment(strain, rate, two_zeta);
    let u = if MUSCLES == muscles::FEEDBACK {
        laws::clamp(laws::feedback_command(neg_beta, rate), limit)
    } else {
        L::splat(strain.ctx(), 0.0)
    };
    (t, c, u)
}

/// The full tension (muscle included) of the segment from node `a` to node `b` of the rows, on
/// `f64`: what the pass forms in the segment's lane.
#[inline(always)]
fn scalar_tension<L: Eight, const MUSCLES: u8>(
    k: &Coefficients<f64>,
    rows: &In<'_, L>,
    a: usize,
    b: usize,
) -> f64 {
    let strain = lane(rows.x, b) - lane(rows.x, a);
    let rate = lane(rows.v, b) - lane(rows.v, a);
    let (t, _, u) = tension::<f64, MUSCLES>(strain, rate, k.two_zeta, k.neg_beta, k.limit);
    if MUSCLES == muscles::FEEDBACK {
        t + u
    } else {
        t
    }
}

/// The drive force on node `i` at this step: each of its drives' values added in the model's
/// order, from `+0` (`FixedStep::pass`).
#[inline(always)]
fn scalar_drive<L: Block>(c: &Consts<L>, phasors: &[Phasor<f64>], i: usize) -> f64 {
    let mut f = 0.0;
    for (d, p) in phasors.iter().enumerate().take(c.drives) {
        if L::get(c.drive_lanes[(i / W) * c.drives + d], i % W) {
            f += p.cos;
        }
    }
    f
}

impl Long {
    /// The long-body path for `shape`, if it has at least [`MIN_NODES`] nodes and the CPU has
    /// AVX-512.
    pub fn new(shape: &Shape) -> Option<Long> {
        if shape.n < MIN_NODES {
            return None;
        }
        let n = shape.n;
        let blocks = n.div_ceil(W);
        let bits = |b: usize, f: &dyn Fn(usize) -> bool| -> u8 {
            (0..W).fold(0u8, |m, l| {
                let i = b * W + l;
                if i < n && f(i) { m | 1 << l } else { m }
            })
        };
        let drives = shape.drive_nodes.len();
        let mut drive_lanes = Vec::with_capacity(blocks * drives);
        for b in 0..blocks {
            for nodes in &shape.drive_nodes {
                drive_lanes.push(bits(b, &|i| nodes.contains(&i)));
            }
        }
        let last = (blocks - 1) * W;
        let right = std::array::from_fn(|l| {
            let i = last + l;
            if i + 1 < n {
                l as u64 + 1
            } else if i + 1 == n && shape.ring {
                W as u64
            } else {
                l as u64
            }
        });
        Some(Long {
            // The Z8 (AVX-512) version has not yet run on an AVX-512 machine (the project's
            // machine has had AVX2 only since session 6): until its bit-identity tests have
            // passed there, AVX-512 CPUs take the Y8 version (AVX2), which they also have.
            #[cfg(target_arch = "x86_64")]
            v4: None,
            #[cfg(target_arch = "x86_64")]
            v3: pulp::x86::V3::try_new(),
            n,
            ring: shape.ring,
            passive_link: shape.passive_link,
            rigid: shape.rigid,
            plain: drives == 0,
            pinned: shape.pinned.clone(),
            driven: (0..blocks).map(|b| bits(b, &|i| shape.driven[i])).collect(),
            drive_lanes,
            drives,
            right,
        })
    }

    /// Steps `rows` (state and counts at time `origin + steps·h`) until `target` steps, or rest
    /// with `stop_at_rest`, or divergence, noting rest in `tally` as the generic path does
    /// (`Compact::run`).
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
        let job = Job {
            long: self,
            k,
            rows,
            origin,
            steps,
            target,
            stop_at_rest,
            tally,
            clock,
        };
        #[cfg(target_arch = "x86_64")]
        if let Some(v4) = self.v4 {
            return self.run_on::<crate::simd::zmm::Z8, EULER, MUSCLES>(v4, job);
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = self.v3 {
            return self.run_on::<crate::simd::ymm::Y8, EULER, MUSCLES>(v3, job);
        }
        self.run_on::<F8, EULER, MUSCLES>((), job)
    }

    /// [`Long::run`] on lane type `L`, compiled for its instructions.
    fn run_on<L: Block, const EULER: bool, const MUSCLES: u8>(
        &self,
        s: L::Ctx,
        job: Job<'_>,
    ) -> Ended {
        // `#[inline(always)]` on each closure: it must be compiled inside the vectorised
        // function (with its instruction set), not beside it. Friction is a compile-time
        // switch, not a branch in the pass: tested per block, the stick rule's branch stayed
        // in the loop, and the motion masks it reads were kept (spilled) across it even when
        // it was never taken.
        match (self.plain, job.k.stick) {
            (true, true) => L::vectorize(
                s,
                #[inline(always)]
                || run_in::<L, EULER, MUSCLES, true, true>(s, job),
            ),
            (true, false) => L::vectorize(
                s,
                #[inline(always)]
                || run_in::<L, EULER, MUSCLES, true, false>(s, job),
            ),
            (false, true) => L::vectorize(
                s,
                #[inline(always)]
                || run_in::<L, EULER, MUSCLES, false, true>(s, job),
            ),
            (false, false) => L::vectorize(
                s,
                #[inline(always)]
                || run_in::<L, EULER, MUSCLES, false, false>(s, job),
            ),
        }
    }

    /// The per-run constants for coefficients `k`.
    fn consts<L: Block>(&self, s: L::Ctx, k: &Coefficients<f64>) -> Consts<L> {
        let n = self.n;
        let blocks = n.div_ceil(W);
        let mask = |bits: u8| {
            let mut m = L::flag(s, false);
            for l in 0..W {
                L::set(&mut m, l, bits >> l & 1 == 1);
            }
            m
        };
        // Pinned and padding lanes: static limits of ±∞ hold them.
        let held = |i: usize| i >= n || self.pinned[i];
        let band_row = |pin: f64, free: f64| -> Vec<L> {
            (0..blocks)
                .map(|b| {
                    let lanes = std::array::from_fn(|l| if held(b * W + l) { pin } else { free });
                    L::from_array(s, lanes)
                })
                .collect()
        };
        let last = n - 1;
        let last_lane = |i: usize| {
            let mut m = L::flag(s, false);
            L::set(&mut m, i % W, true);
            m
        };
        Consts {
            s,
            n,
            blocks,
            passive_link: self.passive_link,
            rigid: self.rigid,
            k: *k,
            h: L::splat(s, k.h),
            two_zeta: L::splat(s, k.two_zeta),
            neg_beta: L::splat(s, k.neg_beta),
            limit: L::splat(s, k.limit),
            neg_forward_kinetic: L::splat(s, k.band.neg_forward_kinetic),
            backward_kinetic: L::splat(s, k.band.backward_kinetic),
            forward_static: band_row(f64::INFINITY, k.band.forward_static),
            neg_backward_static: band_row(f64::NEG_INFINITY, k.band.neg_backward_static),
            driven: self.driven.iter().map(|&b| mask(b)).collect(),
            drive_lanes: self.drive_lanes.iter().map(|&b| mask(b)).collect(),
            drives: self.drives,
            right: L::index(s, self.right),
            muscled: if self.passive_link {
                !last_lane(last)
            } else {
                mask(u8::MAX)
            },
            no_link: if self.ring {
                L::flag(s, false)
            } else {
                last_lane(last)
            },
            real: mask(((1u16 << (n - (blocks - 1) * W)) - 1) as u8),
            pair_first: if self.rigid {
                last_lane(0)
            } else {
                L::flag(s, false)
            },
            pair_last: if self.rigid {
                last_lane(last)
            } else {
                L::flag(s, false)
            },
        }
    }
}

/// The arguments of [`Long::run`].
struct Job<'a> {
    long: &'a Long,
    k: &'a Coefficients<f64>,
    rows: &'a mut Rows<f64>,
    origin: f64,
    steps: &'a mut u64,
    target: u64,
    stop_at_rest: bool,
    tally: &'a mut Tally,
    clock: &'a mut Clock,
}

/// A row of `len` values as blocks (padding lanes 0).
fn pack<L: Eight>(s: L::Ctx, xs: &[f64], blocks: usize) -> Vec<L> {
    (0..blocks)
        .map(|b| {
            L::from_array(
                s,
                std::array::from_fn(|l| xs.get(b * W + l).copied().unwrap_or(0.0)),
            )
        })
        .collect()
}

/// Blocks back into a row of `xs.len()` values.
fn unpack<L: Eight>(blocks: &[L], xs: &mut [f64]) {
    for (i, x) in xs.iter_mut().enumerate() {
        *x = lane(blocks, i);
    }
}

/// The lanes of a row of blocks, the first `n`.
fn lanes<L: Eight>(blocks: &[L], n: usize) -> Vec<f64> {
    (0..n).map(|i| lane(blocks, i)).collect()
}

/// [`Long::run`] on the lane type `L` (`Y8` under AVX2; `Z8` under AVX-512).
#[inline(always)]
fn run_in<L: Block, const EULER: bool, const MUSCLES: u8, const PLAIN: bool, const STICK: bool>(
    s: L::Ctx,
    job: Job<'_>,
) -> Ended {
    let Job {
        long,
        k,
        rows,
        origin,
        steps,
        target,
        stop_at_rest,
        tally,
        clock,
    } = job;
    let n = long.n;
    let c = long.consts::<L>(s, k);
    let blocks = c.blocks;
    let block_rows = |r: &Rows<f64>| Rows {
        x: pack::<L>(s, &r.x, blocks),
        v: pack::<L>(s, &r.v, blocks),
        movements: pack::<L>(s, &r.movements, blocks),
        ledger: Accumulators {
            viscous: pack::<L>(s, &r.ledger.viscous, blocks),
            muscle: pack::<L>(s, &r.ledger.muscle, blocks),
            friction: pack::<L>(s, &r.ledger.friction, blocks),
            drive: pack::<L>(s, &r.ledger.drive, blocks),
        },
    };
    // Both sets start equal: the rows a step does not write (drive work of undriven blocks,
    // muscle work without muscles) stay so.
    let mut set = block_rows(rows);
    let mut other = set.clone();
    // The two sets swap by reference (two pointers a step, not their fourteen rows' headers).
    let (mut now, mut next) = (&mut set, &mut other);
    if !PLAIN {
        clock.at(*steps);
    }
    let start = *steps;
    let mut step_count = start;
    let mut rest_since = tally.rest_since;
    let time = |steps: u64| origin + steps as f64 * k.h;
    let note = |rest_since: &mut Option<f64>, steps: u64, at_rest: bool| {
        if !at_rest {
            *rest_since = None;
        } else if rest_since.is_none() {
            *rest_since = Some(time(steps));
        }
    };
    let zero = L::splat(s, 0.0);
    let ended = loop {
        let phasors: &[Phasor<f64>] = if PLAIN { &[] } else { clock.phasors() };
        if step_count >= target {
            // The rest test of the state reached: a sliding node settles it; else a pass whose
            // step is thrown away (pinned and padding lanes have velocity 0).
            let sliding = now.v.iter().any(|&v| L::any(v.ne(zero)));
            let at_rest =
                !sliding && step::<L, EULER, MUSCLES, PLAIN, STICK>(&c, phasors, now, next).0;
            note(&mut rest_since, step_count, at_rest);
            break if stop_at_rest && at_rest {
                Ended::AtRest
            } else {
                Ended::Reached
            };
        }
        let (at_rest, probe) = step::<L, EULER, MUSCLES, PLAIN, STICK>(&c, phasors, now, next);
        note(&mut rest_since, step_count, at_rest);
        if stop_at_rest && at_rest {
            break Ended::AtRest;
        }
        if L::any(probe.non_finite()) {
            // Dated by the state that is not finite, one step on.
            let t = time(step_count + 1);
            if let Some(d) = first_non_finite(t, &lanes(&next.x, n), &lanes(&next.v, n)) {
                break Ended::Diverged(d);
            }
        }
        std::mem::swap(&mut now, &mut next);
        step_count += 1;
        if !PLAIN {
            clock.step();
        }
    };
    *steps = step_count;
    tally.steps += step_count - start;
    tally.rest_since = rest_since;
    unpack(&now.x, &mut rows.x);
    unpack(&now.v, &mut rows.v);
    unpack(&now.movements, &mut rows.movements);
    unpack(&now.ledger.friction, &mut rows.ledger.friction);
    unpack(&now.ledger.viscous, &mut rows.ledger.viscous);
    unpack(&now.ledger.muscle, &mut rows.ledger.muscle);
    unpack(&now.ledger.drive, &mut rows.ledger.drive);
    ended
}

/// One step from `old` into `new`: whether `old` is at rest, and the probe of the new state
/// (`kernel::Outcome`).
#[inline(always)]
fn step<L: Block, const EULER: bool, const MUSCLES: u8, const PLAIN: bool, const STICK: bool>(
    c: &Consts<L>,
    phasors: &[Phasor<f64>],
    old: &Rows<L>,
    new: &mut Rows<L>,
) -> (bool, L) {
    let s = c.s;
    let (n, last) = (c.n, c.blocks - 1);
    // Cut to the block count where the pass indexes them: one bound for every row.
    let b = c.blocks;
    let (old, new) = (&In::of(old, b, b), &mut Out::of(new, b, b));
    let bands = &Bands {
        forward_static: &c.forward_static[..b],
        neg_backward_static: &c.neg_backward_static[..b],
    };
    let (x_first, v_first) = (old.x[0], old.v[0]);
    let (x_last, v_last) = (old.x[last], old.v[last]);
    // The last block's tensions first: its lane of the ring's link is the link's tension
    // (`kernel::step_with`: formed first), which the first block needs; `+0` without a link.
    // (The same operations as the kernel's on the link's two nodes, in one lane.)
    let last_tensions = tensions::<L, MUSCLES, LAST>(
        c,
        [
            x_last,
            v_last,
            L::permute2(x_last, x_first, c.right),
            L::permute2(v_last, v_first, c.right),
        ],
    );
    let t_link = last_tensions.0.to_array()[(n - 1) % W];
    // The rigid pair's force: the mean of the two ends' forces (docs/model.md §1).
    let pair = if c.rigid {
        let mut f0 = scalar_tension::<L, MUSCLES>(&c.k, old, 0, 1) - t_link;
        let mut f_last = t_link - scalar_tension::<L, MUSCLES>(&c.k, old, n - 2, n - 1);
        if !PLAIN {
            if L::get(c.driven[0], 0) {
                f0 += scalar_drive(c, phasors, 0);
            }
            if L::get(c.driven[last], (n - 1) % W) {
                f_last += scalar_drive(c, phasors, n - 1);
            }
        }
        L::splat(s, 0.5 * (f0 + f_last))
    } else {
        L::splat(s, 0.0)
    };
    let mut sliding = L::flag(s, false);
    // A block that took the frictionless path for blocks without a node at rest: it slides.
    let mut moving = false;
    let mut probe = L::splat(s, 0.0);
    let x1 = old.x[1];
    let v1 = old.v[1];
    let first = block::<L, EULER, MUSCLES, PLAIN, STICK, FIRST>(
        c,
        phasors,
        0,
        pair,
        [x_first, v_first],
        tensions::<L, MUSCLES, FIRST>(
            c,
            [
                x_first,
                v_first,
                L::right(x_first, x1),
                L::right(v_first, v1),
            ],
        ),
        L::splat(s, t_link),
        old,
        bands,
        new,
        &mut sliding,
        &mut moving,
        &mut probe,
    );
    // Each block's state is read again rather than carried from the previous block's right
    // neighbours: the carried tensions, damper forces and velocity sums already fill the
    // sixteen `ymm` registers, and carrying four more made the compiler spill (a load from
    // the rows, in cache, is cheaper than a spill and its reload).
    let mut prev = first;
    for b in 1..last {
        let (x, v) = (old.x[b], old.v[b]);
        let (x_next, v_next) = (old.x[b + 1], old.v[b + 1]);
        let seg = block::<L, EULER, MUSCLES, PLAIN, STICK, MID>(
            c,
            phasors,
            b,
            pair,
            [x, v],
            tensions::<L, MUSCLES, MID>(c, [x, v, L::right(x, x_next), L::right(v, v_next)]),
            prev.t,
            old,
            bands,
            new,
            &mut sliding,
            &mut moving,
            &mut probe,
        );
        segment_ledger::<L, MUSCLES>(b - 1, &prev, L::right(prev.sum, seg.sum), old, new);
        prev = seg;
    }
    let seg = block::<L, EULER, MUSCLES, PLAIN, STICK, LAST>(
        c,
        phasors,
        last,
        pair,
        [x_last, v_last],
        last_tensions,
        prev.t,
        old,
        bands,
        new,
        &mut sliding,
        &mut moving,
        &mut probe,
    );
    segment_ledger::<L, MUSCLES>(last - 1, &prev, L::right(prev.sum, seg.sum), old, new);
    segment_ledger::<L, MUSCLES>(
        last,
        &seg,
        L::permute2(seg.sum, first.sum, c.right),
        old,
        new,
    );
    (!moving && !L::any(sliding), probe)
}

/// Block `b`'s segment tensions (segment `j` in lane `j`, `kernel::segment`) from the block's
/// state and its right neighbours' (`[x, v, x_right, v_right]`): the full tension (muscle
/// included; `+0` on the link an `open` or `rigid` body does not have), the damper's part and
/// the muscle's.
#[inline(always)]
fn tensions<L: Block, const MUSCLES: u8, const EDGE: u8>(
    c: &Consts<L>,
    [x, v, x_right, v_right]: [L; 4],
) -> (L, L, L) {
    let rate = v_right - v;
    let (t, damper, mut u) =
        tension::<L, MUSCLES>(x_right - x, rate, c.two_zeta, c.neg_beta, c.limit);
    let mut t = if MUSCLES == muscles::FEEDBACK {
        if EDGE == LAST && c.passive_link {
            // The passive link: its spring and damper alone, `u = 0`.
            let with = L::select(c.muscled, t + u, t);
            u = L::keep(c.muscled, u);
            with
        } else {
            t + u
        }
    } else {
        t
    };
    if EDGE == LAST {
        // No link (`open`, `rigid`): the head's right tension is `+0`.
        t = L::clear(c.no_link, t);
    }
    (t, damper, u)
}

/// The step of block `b`'s nodes (`kernel::advance_node` on each lane), given the block's
/// state (`[x, v]`), its [`tensions`] and the previous block's tensions: writes the block's
/// state, movements, friction and drive ledgers into `new` (and its damper forces and muscle
/// tensions, for its segment ledgers), and returns what its segment ledgers need. Its sliding
/// nodes go into `sliding`, or, where every node of a frictionless block moves, `moving` is
/// set.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn block<
    L: Block,
    const EULER: bool,
    const MUSCLES: u8,
    const PLAIN: bool,
    const STICK: bool,
    const EDGE: u8,
>(
    c: &Consts<L>,
    phasors: &[Phasor<f64>],
    b: usize,
    pair: L,
    [x, v]: [L; 2],
    (t, damper, u): (L, L, L),
    t_prev: L,
    old: &In<'_, L>,
    bands: &Bands<'_, L>,
    new: &mut Out<'_, L>,
    sliding: &mut L::Mask,
    moving: &mut bool,
    probe: &mut L,
) -> Seg<L> {
    let s = c.s;
    let zero = L::splat(s, 0.0);
    // (Stored at once: held until the block's end, it was spilled and reloaded.)
    new.viscous[b] = damper;
    if MUSCLES != muscles::NONE {
        new.muscle[b] = u;
    }
    // Node i's force: T_i - T_{i-1}.
    let mut f = t - L::left(t_prev, t);
    let driven = !PLAIN && L::any(c.driven[b]);
    let mut drive = zero;
    if driven {
        for (d, p) in phasors.iter().enumerate().take(c.drives) {
            drive = L::select(
                c.drive_lanes[b * c.drives + d],
                drive + L::splat(s, p.cos),
                drive,
            );
        }
        // Only driven nodes get the sum (`+ 0` would turn a -0 into +0).
        f = L::select(c.driven[b], f + drive, f);
    }
    if c.rigid && EDGE != MID {
        // The rigid pair's lanes see the pair's force.
        let lanes = if EDGE == FIRST {
            c.pair_first
        } else {
            c.pair_last
        };
        f = L::select(lanes, pair, f);
    }
    let m = laws::motion(v);
    // Frictionless (`!STICK`), a block none of whose nodes is at rest — every block, on a
    // frictionless body, but at the start, where a node is pinned, in the last block's padding
    // and at an exact zero of a velocity, so the branch is predictable: every node slides the
    // way it moves (`laws::kinetic`, the table's row for it, no static limit to compare), and
    // none starts a movement.
    // (The last block's padding lanes, at rest, do not count: held, `ẍ = +0`, as their band
    // would hold them.)
    let all_moving = !STICK
        && !L::any(if EDGE == LAST {
            m.rest & c.real
        } else {
            m.rest
        });
    let a = if all_moving {
        *moving = true;
        let band = Band {
            forward_static: zero,
            neg_backward_static: zero,
            neg_forward_kinetic: c.neg_forward_kinetic,
            backward_kinetic: c.backward_kinetic,
        };
        let a = laws::kinetic(&band, m.forward, f);
        if EDGE == LAST { L::keep(c.real, a) } else { a }
    } else {
        let band = Band {
            forward_static: bands.forward_static[b],
            neg_backward_static: bands.neg_backward_static[b],
            neg_forward_kinetic: c.neg_forward_kinetic,
            backward_kinetic: c.backward_kinetic,
        };
        // (Pinned and padding lanes: held, `ẍ = +0`, by their infinite band.)
        let fr = laws::friction(&band, &m, f);
        *sliding = *sliding | fr.sliding();
        fr.a
    };
    let raw = v + c.h * a;
    // Without friction nothing stops a node.
    let v_new = if STICK {
        L::clear(laws::stops_sliding(&m, raw), raw)
    } else {
        raw
    };
    let x_new = x + c.h * if EULER { v } else { v_new };
    new.x[b] = x_new;
    new.v[b] = v_new;
    *probe = *probe + if EULER { x_new + v_new } else { x_new };
    let count = old.movements[b];
    new.movements[b] = if all_moving {
        count
    } else {
        L::select(laws::starts(&m, v_new), count + L::splat(s, 1.0), count)
    };
    let sum = v + v_new;
    new.friction[b] = old.friction[b] - ((v_new - v) - c.h * f) * sum;
    if driven {
        let work = old.drive[b];
        new.drive[b] = L::select(c.driven[b], work + drive * sum, work);
    }
    Seg { t, sum }
}

/// The ledgers of block `b`'s segments (`SegmentLedger::add`), whose head nodes' `ẋ + ẋ'` are
/// `sum_right`.
#[inline(always)]
fn segment_ledger<L: Block, const MUSCLES: u8>(
    b: usize,
    seg: &Seg<L>,
    sum_right: L,
    old: &In<'_, L>,
    new: &mut Out<'_, L>,
) {
    let rate = sum_right - seg.sum;
    // (The block left its damper forces and muscle tensions in these entries.)
    new.viscous[b] = old.viscous[b] + new.viscous[b] * rate;
    if MUSCLES != muscles::NONE {
        new.muscle[b] = old.muscle[b] - new.muscle[b] * rate;
    }
}
