//! The fixed step of MODEL.md §4, written once for any lane type.
//!
//! [`step`] is the whole of one `euler` or `symplectic` step — spring, damper and muscle
//! tensions, the friction table, the stick rule, the update, the movement count and the energy
//! ledger — in one pass over the nodes. It is generic over [`Lane`]: with `f64` it is the
//! one-body path ([`FixedStep`](crate::FixedStep)), with an eight-lane type (AVX-512 registers,
//! `src/zmm.rs`, or the portable [`F8`]) it advances eight bodies at once
//! ([`batch`](crate::batch)). All run the same operations in the same order on every lane, so
//! the batched engine gives the one-body results bit for bit by construction, not by keeping two
//! copies in step. (The one-body lanes path, `src/compact.rs`, writes the same operations out for
//! a body whose nodes are the lanes; a test pits it against this kernel.)
//!
//! The pass reads one [`Rows`] (the state and the running counts at the start of the step) and
//! writes another (at its end); the caller keeps the old one when a step must not be taken (the
//! body is at rest and stopping was asked for, or the new state is not finite), so nothing is
//! ever undone.
//!
//! **Order of the pass.** The interior nodes `1..N-1` are streamed in order: each new segment
//! tension gives one node its force, and that node is advanced at once, so no force or tension
//! is stored. The two end nodes are done last, because the `rigid` topology treats them as one
//! body that needs both their forces (MODEL.md §1); the ring's head–tail link tension is formed
//! first. The ledger is kept per node and per segment, as running sums of each one's power
//! ([`Accumulators`]), and summed over the body only when it is read ([`Accumulators::ledger`]):
//! no sum across nodes is needed in the step, which is what lets a vectorised step keep the nodes
//! in lanes (`src/compact.rs`).

use crate::lanes::{F8, M8};
use std::ops::{Add, BitAnd, BitOr, BitXor, Mul, Neg, Not, Sub};

/// A number type the step can run on: `f64` (one body), [`F8`] (eight bodies, one per lane, in
/// portable arrays) or an AVX-512 register of eight bodies (`batch`).
///
/// Every operation is the IEEE one, lane by lane; comparisons follow Rust's (with a NaN, `==`,
/// `<`, `>` are false and `!=` is true). The friction table, the stick rule and the movement
/// test are methods, so that each lane type can give them its best instructions; every lane type
/// must take the same decisions and do the same arithmetic.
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
    /// Which way a node moves at the start of a step, as the lane type keeps it.
    type Motion: Copy;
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
    /// `t` where `m` is set, else `f`.
    fn select(m: Self::Mask, t: Self, f: Self) -> Self;

    /// The motion of a node of velocity `v`. The state a step starts from is always finite (a
    /// step whose result is not is never taken), so `v` is either `0` or of one sign.
    fn motion(ctx: Self::Ctx, v: Self) -> Self::Motion;
    /// The friction table (MODEL.md §2) on a node moving as `m` under non-friction force `f`:
    /// `ẍ = f + G` with `G` the kinetic force of the way it goes, or `ẍ = 0` where it is held
    /// (`G = -f`).
    fn table(k: &Coefficients<Self>, m: Self::Motion, f: Self) -> Friction<Self>;
    /// The stick rule (MODEL.md §4): whether a node moving as `m` whose velocity would become
    /// `raw` is stopped — it was sliding, `raw` is zero or reversed (`raw == 0 || (raw > 0) !=
    /// (ẋ > 0)`), and there is friction.
    fn stops(k: &Coefficients<Self>, m: Self::Motion, raw: Self) -> Self::Mask;
    /// Whether a node moving as `m` starts a movement: it was at rest and `v_new != 0`
    /// (MODEL.md §5).
    fn starts(k: &Coefficients<Self>, m: Self::Motion, v_new: Self) -> Self::Mask;
}

/// `v > 0` and `v != 0`: the motion of the portable lane types.
#[derive(Clone, Copy)]
pub(crate) struct Motion<L: Lane> {
    forward: L::Mask,
    moving: L::Mask,
}

/// The friction table branch-free, from compares and mask logic.
#[inline(always)]
fn portable_table<L: Lane<Motion = Motion<L>>>(
    k: &Coefficients<L>,
    m: Motion<L>,
    f: L,
) -> Friction<L> {
    let zero = L::splat(k.ctx, 0.0);
    let rest = !m.moving;
    let forward = m.forward | (rest & f.gt(k.forward_static));
    // The two static limits bracket 0 (`-γ ≤ 0 ≤ γ_fb γ`), so a resting node cannot break away
    // both ways.
    let backward = (m.moving & !m.forward) | (rest & f.lt(k.neg_backward_static));
    // ẍ = F + G with G the kinetic force of the way the node goes; 0 where it is held.
    let a = L::select(
        forward,
        f + k.neg_forward_kinetic,
        L::select(backward, f + k.backward_kinetic, zero),
    );
    Friction {
        a,
        sliding: forward | backward,
    }
}

impl Lane for f64 {
    type Mask = bool;
    type Ctx = ();
    type Motion = Motion<f64>;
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
    fn select(m: bool, t: Self, f: Self) -> Self {
        if m { t } else { f }
    }
    // One body: branches, which the predictor gets right almost always (a node keeps sliding
    // or stays stuck for many steps), are cheaper than evaluating every case. Same decisions,
    // same arithmetic as the branch-free default.
    #[inline(always)]
    fn table(k: &Coefficients<f64>, m: Motion<f64>, f: f64) -> Friction<f64> {
        let slide = |g: f64| Friction {
            a: f + g,
            sliding: true,
        };
        if m.forward {
            slide(k.neg_forward_kinetic)
        } else if m.moving {
            slide(k.backward_kinetic)
        } else if f > k.forward_static {
            slide(k.neg_forward_kinetic)
        } else if f < k.neg_backward_static {
            slide(k.backward_kinetic)
        } else {
            Friction {
                a: 0.0,
                sliding: false,
            }
        }
    }
    #[inline(always)]
    fn motion(_: (), v: f64) -> Motion<f64> {
        Motion {
            forward: v > 0.0,
            moving: v != 0.0,
        }
    }
    #[inline(always)]
    fn stops(k: &Coefficients<f64>, m: Motion<f64>, raw: f64) -> bool {
        k.stick && m.moving && (raw == 0.0 || (raw > 0.0) != m.forward)
    }
    #[inline(always)]
    fn starts(_: &Coefficients<f64>, m: Motion<f64>, v_new: f64) -> bool {
        !m.moving && v_new != 0.0
    }
}

impl Lane for F8 {
    type Mask = M8;
    type Ctx = ();
    type Motion = Motion<F8>;
    #[inline(always)]
    fn splat(_: (), v: f64) -> Self {
        F8::splat(v)
    }
    #[inline(always)]
    fn flag(_: (), b: bool) -> M8 {
        M8::from_flags([b; crate::lanes::N])
    }
    #[inline(always)]
    fn motion(_: (), v: F8) -> Motion<F8> {
        let zero = F8::splat(0.0);
        Motion {
            forward: v.simd_gt(zero),
            moving: v.simd_ne(zero),
        }
    }
    #[inline(always)]
    fn table(k: &Coefficients<F8>, m: Motion<F8>, f: F8) -> Friction<F8> {
        portable_table(k, m, f)
    }
    #[inline(always)]
    fn stops(k: &Coefficients<F8>, m: Motion<F8>, raw: F8) -> M8 {
        let zero = F8::splat(0.0);
        k.stick & m.moving & (raw.simd_eq(zero) | (raw.simd_gt(zero) ^ m.forward))
    }
    #[inline(always)]
    fn starts(_: &Coefficients<F8>, m: Motion<F8>, v_new: F8) -> M8 {
        !m.moving & v_new.simd_ne(F8::splat(0.0))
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
    fn select(m: M8, t: Self, f: Self) -> Self {
        m.select(t, f)
    }
}

/// How the muscle tensions of a step are found (a const parameter of [`step`], so that each
/// case compiles to its own loop).
pub(crate) mod muscles {
    /// No muscles: the passive body (`u = 0`, not even added).
    pub const NONE: u8 = 0;
    /// `u_j = clamp(-β ṡ_j, 0, d)` formed in the pass (MODEL.md §2), on the lanes whose
    /// [`Coefficients::feedback`](super::Coefficients::feedback) flag is set (0 on the others).
    pub const FEEDBACK: u8 = 1;
    /// Tensions given per segment, already clamped (any other controller).
    pub const GIVEN: u8 = 2;
}

/// The shape shared by every lane: node count, topology, pinned and driven nodes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Shape {
    /// Node count `N`.
    pub n: usize,
    /// Whether the head–tail link is a segment (`ring`, `ring-passive-link`).
    pub ring: bool,
    /// Whether that link has no muscle (`ring-passive-link`): its tension is never added.
    pub passive_link: bool,
    /// Whether head and tail move as one body (`rigid`).
    pub rigid: bool,
    /// Pinned flag of each node.
    pub pinned: Vec<bool>,
    /// Whether each node receives a drive force.
    pub driven: Vec<bool>,
    /// No node is pinned or driven: the pass need not look.
    pub plain: bool,
}

impl Shape {
    /// The shape of `model`.
    pub fn of(model: &crate::Model) -> Shape {
        let mut driven = vec![false; model.nodes()];
        for d in model.drives() {
            for &i in &d.nodes {
                driven[i] = true;
            }
        }
        let pinned = model.pinned_mask().to_vec();
        Shape {
            n: model.nodes(),
            ring: model.topology().has_link_segment(),
            passive_link: model.topology() == crate::Topology::RingPassiveLink,
            rigid: model.topology() == crate::Topology::Rigid,
            plain: !pinned.iter().chain(&driven).any(|&b| b),
            pinned,
            driven,
        }
    }
    /// Segment count.
    pub fn segments(&self) -> usize {
        if self.ring { self.n } else { self.n - 1 }
    }
}

/// Per-lane coefficients of the step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Coefficients<L: Lane> {
    /// What it takes to make a lane value.
    pub ctx: L::Ctx,
    /// Time step `h`.
    pub h: L,
    /// `2ζ`.
    pub two_zeta: L,
    /// `-β`.
    pub neg_beta: L,
    /// Muscle saturation `d`.
    pub limit: L,
    /// Lanes under strain-rate feedback ([`muscles::FEEDBACK`]).
    pub feedback: L::Mask,
    /// Static limit against forward motion, `γ_fb γ`.
    pub forward_static: L,
    /// Minus the static limit against backward motion, `-γ`.
    pub neg_backward_static: L,
    /// Friction while sliding forward, `-γ_fb γ_ks γ`.
    pub neg_forward_kinetic: L,
    /// Friction while sliding backward, `γ_ks γ`.
    pub backward_kinetic: L,
    /// Lanes with friction (`γ > 0`): only there does the stick rule stop a node.
    pub stick: L::Mask,
    /// Whether any lane has friction: if none has, the stick rule is skipped.
    pub any_stick: bool,
}

impl Coefficients<f64> {
    /// Every coefficient zero, every flag off: an empty lane.
    pub fn zero() -> Self {
        Coefficients {
            ctx: (),
            h: 0.0,
            two_zeta: 0.0,
            neg_beta: 0.0,
            limit: 0.0,
            feedback: false,
            forward_static: 0.0,
            neg_backward_static: 0.0,
            neg_forward_kinetic: 0.0,
            backward_kinetic: 0.0,
            stick: false,
            any_stick: false,
        }
    }

    /// The coefficients of `model` with step `h` and feedback gain `beta` (if any).
    pub fn of(model: &crate::Model, h: f64, beta: Option<f64>) -> Self {
        let f = model.friction();
        let (neg_backward_static, forward_static) = f.static_band();
        Coefficients {
            ctx: (),
            h,
            two_zeta: 2.0 * model.zeta(),
            neg_beta: -beta.unwrap_or(0.0),
            limit: model.muscle_limit(),
            feedback: beta.is_some(),
            forward_static,
            neg_backward_static,
            neg_forward_kinetic: f.kinetic(true),
            backward_kinetic: f.kinetic(false),
            stick: f.is_active(),
            any_stick: f.is_active(),
        }
    }
}

/// The state and running counts of every node and segment, one [`Lane`] each: what a step
/// reads (at its start) and writes (at its end).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Rows<L> {
    /// Displacement of each node.
    pub x: Vec<L>,
    /// Velocity of each node.
    pub v: Vec<L>,
    /// Movements (sliding episodes) started by each node, counted in `f64` (exact below 2⁵³).
    pub movements: Vec<L>,
    /// Accumulators of the ledger.
    pub ledger: Accumulators<L>,
}

/// The energy ledger kept per node and per segment (MODEL.md §3): each entry is the running sum
/// of one node's or segment's power over the steps, in the units [`Accumulators::terms`]
/// explains.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Accumulators<L> {
    /// Viscous loss of each segment.
    pub viscous: Vec<L>,
    /// Muscle work of each segment.
    pub muscle: Vec<L>,
    /// Friction loss of each node, the stiction impulse included.
    pub friction: Vec<L>,
    /// Drive work on each node.
    pub drive: Vec<L>,
}

impl<L> Rows<L> {
    /// Every row vector: state, movements, then the ledger's.
    pub fn vectors_mut(&mut self) -> [&mut Vec<L>; 7] {
        let a = &mut self.ledger;
        [
            &mut self.x,
            &mut self.v,
            &mut self.movements,
            &mut a.viscous,
            &mut a.muscle,
            &mut a.friction,
            &mut a.drive,
        ]
    }
}

impl<L: Lane> Rows<L> {
    /// All zeros for `shape`.
    pub fn zeros(shape: &Shape, ctx: L::Ctx) -> Self {
        let zero = L::splat(ctx, 0.0);
        let (n, s) = (shape.n, shape.segments());
        Rows {
            x: vec![zero; n],
            v: vec![zero; n],
            movements: vec![zero; n],
            ledger: Accumulators {
                viscous: vec![zero; s],
                muscle: vec![zero; s],
                friction: vec![zero; n],
                drive: vec![zero; n],
            },
        }
    }
}

impl Accumulators<f64> {
    /// The four ledger terms (viscous, friction, muscle work, drive work) of a run with step
    /// `h`: each entry summed over the body in index order, then scaled. The step adds its
    /// powers times `ẋ + ẋ'`, twice the mean velocity, and friction's already times `h` (see
    /// `advance_node`), so the scales are `h/2` and `1/2`.
    pub fn terms(&self, h: f64) -> [f64; 4] {
        let sum = |xs: &[f64]| xs.iter().fold(0.0, |s, &x| s + x);
        let half_h = 0.5 * h;
        [
            half_h * sum(&self.viscous),
            0.5 * sum(&self.friction),
            half_h * sum(&self.muscle),
            half_h * sum(&self.drive),
        ]
    }

    /// `base` with the terms accumulated over a run with step `h` added.
    pub fn ledger(&self, base: crate::Ledger, h: f64) -> crate::Ledger {
        let [viscous, friction, muscle, drive] = self.terms(h);
        crate::Ledger {
            viscous: base.viscous + viscous,
            friction: base.friction + friction,
            muscle_work: base.muscle_work + muscle,
            drive_work: base.drive_work + drive,
            ..base
        }
    }
}

/// What a step found, per lane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Outcome<L: Lane> {
    /// Whether the state at the start of the step is at rest: every node that the friction
    /// table sees is stuck (MODEL.md §5).
    pub at_rest: L::Mask,
    /// A sum over the new state that is not finite whenever the state is not: `Σ x'` for
    /// semi-implicit Euler (its `x' = x + h ẋ'` is finite only if `ẋ'` is), `Σ (x' + ẋ')` for
    /// forward Euler. A non-finite term can never cancel, but a finite state may overflow the
    /// sum, so a non-finite probe is a reason to look, not a verdict.
    pub probe: L,
}

/// What the friction table says of one node.
pub(crate) struct Friction<L: Lane> {
    /// Acceleration `ẍ_i = F_i + G_i` (0 where stuck).
    a: L,
    /// Held by static friction.
    /// Sliding or breaking away: not held by static friction.
    sliding: L::Mask,
}

/// Views of the rows a step reads, cut to the node and segment counts once (so that the
/// compiler sees every index in range).
struct In<'a, L> {
    x: &'a [L],
    v: &'a [L],
    movements: &'a [L],
    friction: &'a [L],
    drive: &'a [L],
}

/// Mutable views of the rows a step writes.
struct Out<'a, L> {
    x: &'a mut [L],
    v: &'a mut [L],
    movements: &'a mut [L],
    friction: &'a mut [L],
    drive: &'a mut [L],
}

/// Advances node `i` from its friction: the stick rule, the update, the movement count, the
/// friction and drive ledgers. `f` is the non-friction force the friction table was given.
/// Returns `ẋ + ẋ'`, twice the step's mean velocity, and adds what must be finite to `probe`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn advance_node<L: Lane, const EULER: bool>(
    k: &Coefficients<L>,
    old: &In<'_, L>,
    out: &mut Out<'_, L>,
    i: usize,
    m: L::Motion,
    fr: &Friction<L>,
    f: L,
    drive: Option<L>,
    probe: &mut L,
) -> L {
    let zero = L::splat(k.ctx, 0.0);
    let (x, v) = (old.x[i], old.v[i]);
    let raw = v + k.h * fr.a;
    // Without friction anywhere nothing is ever stopped (a loop-invariant branch).
    let v_new = if k.any_stick {
        L::select(L::stops(k, m, raw), zero, raw)
    } else {
        raw
    };
    let x_new = x + k.h * if EULER { v } else { v_new };
    out.x[i] = x_new;
    out.v[i] = v_new;
    // Semi-implicit Euler's x' = x + h ẋ' is finite only if ẋ' is (x is finite, h > 0): one
    // term tells for both. Forward Euler's x' does not see ẋ'.
    *probe = *probe + if EULER { x_new + v_new } else { x_new };
    // A movement starts when a node at rest begins to slide (MODEL.md §5).
    let started = L::starts(k, m, v_new);
    let count = old.movements[i];
    out.movements[i] = L::select(started, count + L::splat(k.ctx, 1.0), count);
    // Every power is integrated with the step's mean velocity (ẋ + ẋ')/2, the trapezoid rule
    // (the 1/2 is applied when the ledger is read). Friction's impulse over the step is
    // h G = ẋ' - ẋ - h F: the velocity change that the other forces do not explain, the stick
    // rule's stop included.
    let sum = v + v_new;
    out.friction[i] = old.friction[i] - ((v_new - v) - k.h * f) * sum;
    if let Some(d) = drive {
        out.drive[i] = old.drive[i] + d * sum;
    }
    sum
}

impl<L: Lane> Friction<L> {
    /// The acceleration `a` of a node, and whether it slides (is not held).
    #[inline(always)]
    pub fn new(a: L, sliding: L::Mask) -> Self {
        Friction { a, sliding }
    }
    /// A pinned node: no friction, no acceleration, and not seen by the rest test.
    #[inline(always)]
    fn still(k: &Coefficients<L>) -> Self {
        Friction {
            a: L::splat(k.ctx, 0.0),
            sliding: L::flag(k.ctx, false),
        }
    }
}

/// The friction of a node (none if it is pinned), or-ing whether it slides into `sliding`.
#[inline(always)]
fn node_friction<L: Lane>(
    k: &Coefficients<L>,
    pinned: bool,
    m: L::Motion,
    f: L,
    sliding: &mut L::Mask,
) -> Friction<L> {
    if pinned {
        Friction::still(k)
    } else {
        let fr = L::table(k, m, f);
        *sliding = *sliding | fr.sliding;
        fr
    }
}

/// Segment `j` from node `a` (its tail side) to node `b`: its tension `T = s + 2ζ ṡ + u`, its
/// damper force `2ζ ṡ` and its muscle tension `u` (MODEL.md §2: the sum over segments is
/// `-D2 x - 2ζ D2 ẋ + B u`, without forming `D2`).
#[inline(always)]
fn segment<L: Lane, const MUSCLES: u8>(
    k: &Coefficients<L>,
    x: &[L],
    v: &[L],
    tensions: &[L],
    j: usize,
    a: usize,
    b: usize,
) -> (L, L, L) {
    let zero = L::splat(k.ctx, 0.0);
    let rate = v[b] - v[a];
    let c = k.two_zeta * rate;
    let t = (x[b] - x[a]) + c;
    match MUSCLES {
        muscles::NONE => (t, c, zero),
        muscles::FEEDBACK => {
            // clamp(-β ṡ, 0, d) by comparisons, not min/max: those would turn a NaN into a
            // bound and hide a divergence.
            let raw = k.neg_beta * rate;
            let clamped = L::select(raw.lt(zero), zero, L::select(raw.gt(k.limit), k.limit, raw));
            // Lanes without feedback keep the passive tension as it is (not `+ 0`, which would
            // turn a -0 into +0), so that they match a passive body to the bit.
            let u = L::select(k.feedback, clamped, zero);
            (L::select(k.feedback, t + u, t), c, u)
        }
        _ => {
            let u = tensions[j];
            (t + u, c, u)
        }
    }
}

/// The per-segment ledger rows a step reads and writes.
struct SegmentLedger<'a, L> {
    old_viscous: &'a [L],
    old_muscle: &'a [L],
    viscous: &'a mut [L],
    muscle: &'a mut [L],
}

impl<L: Lane> SegmentLedger<'_, L> {
    /// The step's ledger of segment `j` (damper force `c`, muscle tension `u`), whose ends
    /// moved with velocities summing to `tail` and `head` over the step (`ẋ + ẋ'`).
    #[inline(always)]
    fn add<const MUSCLES: u8>(&mut self, j: usize, c: L, u: L, tail: L, head: L) {
        let rate = head - tail;
        self.viscous[j] = self.old_viscous[j] + c * rate;
        if MUSCLES != muscles::NONE {
            self.muscle[j] = self.old_muscle[j] - u * rate;
        }
    }
}

/// One fixed step of every lane, from `old` into `new` (MODEL.md §4): see the module
/// documentation for the order of the pass. `n` is `shape.n`, passed apart so that a caller can
/// give it as a constant and have the loop unrolled. `tensions` are the clamped muscle tensions
/// per segment for [`muscles::GIVEN`] (ignored otherwise); `drive` the drive force on each node
/// (read where `shape.driven`).
#[inline(always)]
pub(crate) fn step<L: Lane, const EULER: bool, const MUSCLES: u8>(
    shape: &Shape,
    n: usize,
    k: &Coefficients<L>,
    tensions: &[L],
    drive: &[L],
    old: &Rows<L>,
    new: &mut Rows<L>,
) -> Outcome<L> {
    // The common body (nothing pinned, nothing driven) gets a loop without those tests.
    if shape.plain {
        step_with::<L, EULER, MUSCLES, true>(shape, n, k, tensions, drive, old, new)
    } else {
        step_with::<L, EULER, MUSCLES, false>(shape, n, k, tensions, drive, old, new)
    }
}

/// [`step`], for a body with no pinned and no driven node if `PLAIN`.
#[inline(always)]
fn step_with<L: Lane, const EULER: bool, const MUSCLES: u8, const PLAIN: bool>(
    shape: &Shape,
    n: usize,
    k: &Coefficients<L>,
    tensions: &[L],
    drive: &[L],
    old: &Rows<L>,
    new: &mut Rows<L>,
) -> Outcome<L> {
    let zero = L::splat(k.ctx, 0.0);
    let last = n - 1;
    let segments = if shape.ring { n } else { n - 1 };
    let (x, v) = (&old.x[..n], &old.v[..n]);
    let (pinned, driven, drive) = (&shape.pinned[..n], &shape.driven[..n], &drive[..n]);
    let tensions = if MUSCLES == muscles::GIVEN {
        &tensions[..segments]
    } else {
        tensions
    };
    let (old_viscous, old_muscle) = (
        &old.ledger.viscous[..segments],
        &old.ledger.muscle[..segments],
    );
    let old = In {
        x,
        v,
        movements: &old.movements[..n],
        friction: &old.ledger.friction[..n],
        drive: &old.ledger.drive[..n],
    };
    let (s_link, s_body) = (last, n.saturating_sub(2));
    let (t_link, c_link, u_link) = if shape.passive_link {
        // No muscle on the link: its tension is the spring and damper alone, `u = 0`.
        segment::<L, { muscles::NONE }>(k, x, v, tensions, s_link, last, 0)
    } else if shape.ring {
        segment::<L, MUSCLES>(k, x, v, tensions, s_link, last, 0)
    } else {
        (zero, zero, zero)
    };
    let (t0, c0, u0) = segment::<L, MUSCLES>(k, x, v, tensions, 0, 0, 1);

    let Rows {
        x: x_new,
        v: v_new,
        movements,
        ledger: acc,
    } = new;
    let (viscous, muscle) = (&mut acc.viscous[..segments], &mut acc.muscle[..segments]);
    let mut out = Out {
        x: &mut x_new[..n],
        v: &mut v_new[..n],
        movements: &mut movements[..n],
        friction: &mut acc.friction[..n],
        drive: &mut acc.drive[..n],
    };
    let mut probe = zero;
    // Whether any node the friction table sees slides: the body is at rest if none does.
    let mut sliding = L::flag(k.ctx, false);
    let mut ledger = SegmentLedger {
        old_viscous,
        old_muscle,
        viscous,
        muscle,
    };

    // The interior nodes, streamed: node i's force is T_i - T_{i-1}.
    let (mut t_prev, mut c_prev, mut u_prev) = (t0, c0, u0);
    let (mut first_mean, mut mean_prev) = (zero, zero);
    for i in 1..last {
        let (t, c, u) = segment::<L, MUSCLES>(k, x, v, tensions, i, i, i + 1);
        let mut f = t - t_prev;
        let d = if !PLAIN && driven[i] {
            Some(drive[i])
        } else {
            None
        };
        if let Some(d) = d {
            f = f + d;
        }
        let m = L::motion(k.ctx, v[i]);
        let fr = node_friction(k, !PLAIN && pinned[i], m, f, &mut sliding);
        let mean = advance_node::<L, EULER>(k, &old, &mut out, i, m, &fr, f, d, &mut probe);
        if i == 1 {
            first_mean = mean;
        } else {
            ledger.add::<MUSCLES>(i - 1, c_prev, u_prev, mean_prev, mean);
        }
        (t_prev, c_prev, u_prev, mean_prev) = (t, c, u, mean);
    }

    // The end nodes: tail 0 (pushed by segment 0 and pulled by the link) and head N-1.
    let mut f0 = t0 - t_link;
    let mut f_last = t_link - t_prev;
    let d0 = if driven[0] { Some(drive[0]) } else { None };
    let d_last = if driven[last] {
        Some(drive[last])
    } else {
        None
    };
    if let Some(d) = d0 {
        f0 = f0 + d;
    }
    if let Some(d) = d_last {
        f_last = f_last + d;
    }
    // Each end's friction, and the force its table saw.
    let (fr0, fr_last, f0, f_last) = if shape.rigid {
        // Head and tail are one body of mass 2 (MODEL.md §1): average their forces and apply
        // the friction table once; each node contributes its own band, so the pair holds twice
        // the force of one node.
        let f = L::splat(k.ctx, 0.5) * (f0 + f_last);
        if pinned[0] {
            (Friction::still(k), Friction::still(k), f, f)
        } else {
            let fr = L::table(k, L::motion(k.ctx, v[0]), f);
            sliding = sliding | fr.sliding;
            let twin = Friction {
                a: fr.a,
                sliding: fr.sliding,
            };
            (fr, twin, f, f)
        }
    } else {
        (
            node_friction(k, pinned[0], L::motion(k.ctx, v[0]), f0, &mut sliding),
            node_friction(
                k,
                pinned[last],
                L::motion(k.ctx, v[last]),
                f_last,
                &mut sliding,
            ),
            f0,
            f_last,
        )
    };
    let (m0, m_last) = (L::motion(k.ctx, v[0]), L::motion(k.ctx, v[last]));
    let mean0 = advance_node::<L, EULER>(k, &old, &mut out, 0, m0, &fr0, f0, d0, &mut probe);
    let mean_last = advance_node::<L, EULER>(
        k, &old, &mut out, last, m_last, &fr_last, f_last, d_last, &mut probe,
    );

    // The segments that touch an end node: 0, N-2 (the same one when N = 2) and the link.
    if n >= 3 {
        ledger.add::<MUSCLES>(0, c0, u0, mean0, first_mean);
    } else {
        mean_prev = mean0;
    }
    ledger.add::<MUSCLES>(s_body, c_prev, u_prev, mean_prev, mean_last);
    if shape.ring {
        ledger.add::<MUSCLES>(s_link, c_link, u_link, mean_last, mean0);
    }
    Outcome {
        at_rest: !sliding,
        probe,
    }
}
