//! The fixed step of docs/model.md §4, written once for any lane type.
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
//! body that needs both their forces (docs/model.md §1); the ring's head–tail link tension is formed
//! first. The ledger is kept per node and per segment, as running sums of each one's power
//! ([`Accumulators`]), and summed over the body only when it is read ([`Accumulators::ledger`]):
//! no sum across nodes is needed in the step, which is what lets a vectorised step keep the nodes
//! in lanes (`src/compact.rs`).

use crate::laws::{self, Band, Friction, Motion};
use crate::simd::Lane;

/// A node the friction table does not see (pinned): no acceleration, not sliding.
#[inline(always)]
fn still<L: Lane>(k: &Coefficients<L>) -> Friction<L> {
    let no = L::flag(k.ctx, false);
    Friction {
        a: L::splat(k.ctx, 0.0),
        forward: no,
        backward: no,
    }
}

pub(crate) mod muscles {
    /// No muscles: the passive body (`u = 0`, not even added).
    pub const NONE: u8 = 0;
    /// `u_j = clamp(-β ṡ_j, 0, d)` formed in the pass (docs/model.md §2), on the lanes whose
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
    /// The nodes of each drive, in the model's order.
    pub drive_nodes: Vec<Vec<usize>>,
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
            drive_nodes: model.drives().iter().map(|d| d.nodes.clone()).collect(),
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
    /// The friction table's four numbers.
    pub band: Band<L>,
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
            band: Band {
                forward_static: 0.0,
                neg_backward_static: 0.0,
                neg_forward_kinetic: 0.0,
                backward_kinetic: 0.0,
            },
            stick: false,
            any_stick: false,
        }
    }

    /// The coefficients of `model` with step `h` and feedback gain `beta` (if any).
    pub fn of(model: &crate::Model, h: f64, beta: Option<f64>) -> Self {
        let f = model.friction();
        Coefficients {
            ctx: (),
            h,
            two_zeta: 2.0 * model.zeta(),
            neg_beta: -beta.unwrap_or(0.0),
            limit: model.muscle_limit(),
            feedback: beta.is_some(),
            band: *f.band(),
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

/// The energy ledger kept per node and per segment (docs/model.md §3): each entry is the running sum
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
    /// table sees is stuck (docs/model.md §5).
    pub at_rest: L::Mask,
    /// A sum over the new state that is not finite whenever the state is not: `Σ x'` for
    /// semi-implicit Euler (its `x' = x + h ẋ'` is finite only if `ẋ'` is), `Σ (x' + ẋ')` for
    /// forward Euler. A non-finite term can never cancel, but a finite state may overflow the
    /// sum, so a non-finite probe is a reason to look, not a verdict.
    pub probe: L,
}

/// Views of the rows a step reads, cut once to the node and segment counts (the long-body path,
/// `long.rs`, gives its block count for both), so that the compiler sees every index in range:
/// indexed through each `Vec`, every row has its own length, not known to be the count, and
/// every index is checked against it (ten compare-and-branch pairs a block on the long path,
/// and the lengths spilled). One bound covers them all. The one set of views the generic and
/// the long-body paths read through.
pub(crate) struct In<'a, L> {
    pub x: &'a [L],
    pub v: &'a [L],
    pub movements: &'a [L],
    pub friction: &'a [L],
    pub drive: &'a [L],
    pub viscous: &'a [L],
    pub muscle: &'a [L],
}

/// Mutable views of the rows a step writes, cut as [`In`]'s.
pub(crate) struct Out<'a, L> {
    pub x: &'a mut [L],
    pub v: &'a mut [L],
    pub movements: &'a mut [L],
    pub friction: &'a mut [L],
    pub drive: &'a mut [L],
    pub viscous: &'a mut [L],
    pub muscle: &'a mut [L],
}

impl<'a, L> In<'a, L> {
    /// The rows of `r`, `nodes` entries of each node row and `segments` of each segment row.
    /// (`#[inline(always)]`: the compiler must see the cut where the views are indexed.)
    #[inline(always)]
    pub fn of(r: &'a Rows<L>, nodes: usize, segments: usize) -> Self {
        In {
            x: &r.x[..nodes],
            v: &r.v[..nodes],
            movements: &r.movements[..nodes],
            friction: &r.ledger.friction[..nodes],
            drive: &r.ledger.drive[..nodes],
            viscous: &r.ledger.viscous[..segments],
            muscle: &r.ledger.muscle[..segments],
        }
    }
}

impl<'a, L> Out<'a, L> {
    /// The rows of `r`, cut as [`In::of`] cuts them.
    #[inline(always)]
    pub fn of(r: &'a mut Rows<L>, nodes: usize, segments: usize) -> Self {
        let a = &mut r.ledger;
        Out {
            x: &mut r.x[..nodes],
            v: &mut r.v[..nodes],
            movements: &mut r.movements[..nodes],
            friction: &mut a.friction[..nodes],
            drive: &mut a.drive[..nodes],
            viscous: &mut a.viscous[..segments],
            muscle: &mut a.muscle[..segments],
        }
    }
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
    m: Motion<L::Mask>,
    fr: &Friction<L>,
    f: L,
    drive: Option<L>,
    probe: &mut L,
) -> L {
    let (x, v) = (old.x[i], old.v[i]);
    let raw = v + k.h * fr.a;
    // Without friction anywhere nothing is ever stopped (a loop-invariant branch).
    let v_new = if k.any_stick {
        L::clear(laws::stops(k.stick, &m, raw), raw)
    } else {
        raw
    };
    let x_new = x + k.h * if EULER { v } else { v_new };
    out.x[i] = x_new;
    out.v[i] = v_new;
    // Semi-implicit Euler's x' = x + h ẋ' is finite only if ẋ' is (x is finite, h > 0): one
    // term tells for both. Forward Euler's x' does not see ẋ'.
    *probe = *probe + if EULER { x_new + v_new } else { x_new };
    // A movement starts when a node at rest begins to slide (docs/model.md §5).
    let started = laws::starts(&m, v_new);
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

/// The friction of a node (none if it is pinned), or-ing whether it slides into `sliding`.
#[inline(always)]
fn node_friction<L: Lane>(
    k: &Coefficients<L>,
    pinned: bool,
    m: &Motion<L::Mask>,
    f: L,
    sliding: &mut L::Mask,
) -> Friction<L> {
    if pinned {
        still(k)
    } else {
        let fr = laws::friction(&k.band, m, f);
        *sliding = *sliding | fr.sliding();
        fr
    }
}

/// Segment `j` from node `a` (its tail side) to node `b`: its tension `T = s + 2ζ ṡ + u`, its
/// damper force `2ζ ṡ` and its muscle tension `u` (docs/model.md §2: the sum over segments is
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
    let (t, c) = laws::segment(x[b] - x[a], rate, k.two_zeta);
    match MUSCLES {
        muscles::NONE => (t, c, zero),
        muscles::FEEDBACK => {
            let clamped = laws::clamp(laws::feedback_command(k.neg_beta, rate), k.limit);
            // Lanes without feedback keep the passive tension as it is (not `+ 0`, which would
            // turn a -0 into +0), so that they match a passive body to the bit.
            let u = L::keep(k.feedback, clamped);
            (L::select(k.feedback, t + u, t), c, u)
        }
        _ => {
            let u = tensions[j];
            (t + u, c, u)
        }
    }
}

/// The step's ledger of segment `j` (damper force `c`, muscle tension `u`), whose ends moved
/// with velocities summing to `tail` and `head` over the step (`ẋ + ẋ'`).
#[inline(always)]
fn add_segment<L: Lane, const MUSCLES: u8>(
    old: &In<'_, L>,
    out: &mut Out<'_, L>,
    j: usize,
    c: L,
    u: L,
    tail: L,
    head: L,
) {
    let rate = head - tail;
    out.viscous[j] = old.viscous[j] + c * rate;
    if MUSCLES != muscles::NONE {
        out.muscle[j] = old.muscle[j] - u * rate;
    }
}

/// One fixed step of every lane, from `old` into `new` (docs/model.md §4): see the module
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
    let old = In::of(old, n, segments);
    let (x, v) = (old.x, old.v);
    let (pinned, driven, drive) = (&shape.pinned[..n], &shape.driven[..n], &drive[..n]);
    let tensions = if MUSCLES == muscles::GIVEN {
        &tensions[..segments]
    } else {
        tensions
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

    let mut out = Out::of(new, n, segments);
    let mut probe = zero;
    // Whether any node the friction table sees slides: the body is at rest if none does.
    let mut sliding = L::flag(k.ctx, false);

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
        let m = laws::motion(v[i]);
        let fr = node_friction(k, !PLAIN && pinned[i], &m, f, &mut sliding);
        let mean = advance_node::<L, EULER>(k, &old, &mut out, i, m, &fr, f, d, &mut probe);
        if i == 1 {
            first_mean = mean;
        } else {
            add_segment::<L, MUSCLES>(&old, &mut out, i - 1, c_prev, u_prev, mean_prev, mean);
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
        // Head and tail are one body of mass 2 (docs/model.md §1): average their forces and apply
        // the friction table once; each node contributes its own band, so the pair holds twice
        // the force of one node.
        let f = L::splat(k.ctx, 0.5) * (f0 + f_last);
        if pinned[0] {
            (still(k), still(k), f, f)
        } else {
            let fr = laws::friction(&k.band, &laws::motion(v[0]), f);
            sliding = sliding | fr.sliding();
            (fr, fr, f, f)
        }
    } else {
        (
            node_friction(k, pinned[0], &laws::motion(v[0]), f0, &mut sliding),
            node_friction(
                k,
                pinned[last],
                &laws::motion(v[last]),
                f_last,
                &mut sliding,
            ),
            f0,
            f_last,
        )
    };
    let (m0, m_last) = (laws::motion(v[0]), laws::motion(v[last]));
    let mean0 = advance_node::<L, EULER>(k, &old, &mut out, 0, m0, &fr0, f0, d0, &mut probe);
    let mean_last = advance_node::<L, EULER>(
        k, &old, &mut out, last, m_last, &fr_last, f_last, d_last, &mut probe,
    );

    // The segments that touch an end node: 0, N-2 (the same one when N = 2) and the link.
    if n >= 3 {
        add_segment::<L, MUSCLES>(&old, &mut out, 0, c0, u0, mean0, first_mean);
    } else {
        mean_prev = mean0;
    }
    add_segment::<L, MUSCLES>(&old, &mut out, s_body, c_prev, u_prev, mean_prev, mean_last);
    if shape.ring {
        add_segment::<L, MUSCLES>(&old, &mut out, s_link, c_link, u_link, mean_last, mean0);
    }
    Outcome {
        at_rest: !sliding,
        probe,
    }
}
