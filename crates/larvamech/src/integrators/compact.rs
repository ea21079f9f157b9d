//! One body with its nodes in the lanes of AVX-512 registers: the fixed step of `src/kernel.rs`
//! for the common body (`ring` or `open`, 2–32 nodes, passive or strain-rate feedback, with any
//! pinned nodes and any drives), where a step is a few dozen vector instructions and the whole
//! run between two samples stays in registers.
//!
//! A pinned node is a lane whose static friction limits are `±∞`: its velocity is 0 (a pinned
//! node's always is), so the friction table holds it with `ẍ = +0` and it never slides — what
//! the kernel's `still` gives, at no cost in the loop. A driven node's force gets the sum of its
//! drives' values, which come from the drive clock (`laws::drive`), one scalar phasor per drive
//! broadcast into the lanes of the drive's nodes; a body without drives runs a loop without
//! them.
//!
//! Node `i` is lane `i % 8` of register `i / 8` of `R = ⌈N / 8⌉` registers (lanes `N..8R` are
//! padding that stays zero).
//! The ring's stencil is two lane permutations: `next` (lane `i` gets lane `i + 1`, the head
//! gets the tail for a `ring`, itself for `open`) and `prev` (lane `i` gets lane `i - 1`, the
//! tail gets the head). With them, segment `j` lives in lane `j`: an `open` body's missing link
//! joins the head to itself, so its tension is exactly `+0`, which is what the kernel uses for
//! it. Padding lanes point at themselves and feel no force.
//!
//! Every lane does exactly the operations of [`kernel::step`](crate::kernel) on its node and
//! segment, in the same order, and the ledger is kept per node and segment as there: the results
//! are the kernel's to the bit (`integrator::tests` compares the two paths). The registers are
//! the batch's AVX-512 lane type ([`Z8`], `src/zmm.rs`), `R` at a time. A lane's neighbour is
//! always in its own register or the next one (the last register's next is the first, since the
//! head is in it), so each permutation is one two-register instruction per register.

use super::kernel::{Coefficients, Rows, Shape, muscles};
use crate::laws::drive::Clock;
use crate::laws::{self, Band};
use crate::ledger::Tally;
use crate::model::first_non_finite;
use crate::simd::zmm::{K8, Z8};
use crate::simd::{Eight, Lane};
use pulp::x86::V4;
use std::arch::x86_64::__m512i;
use std::ops::{Add, BitAnd, BitOr, BitXor, Mul, Neg, Not, Sub};

/// The largest body this path takes (four registers).
pub(crate) const MAX_NODES: usize = 32;

/// `8R` lanes in `R` registers.
#[derive(Clone, Copy)]
pub(crate) struct Pair<const R: usize>([Z8; R]);

/// `8R` lane flags in `R` mask registers.
#[derive(Clone, Copy)]
pub(crate) struct Flags<const R: usize>([K8; R]);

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
    ($ty:ident, $trait:ident, $method:ident) => {
        impl<const R: usize> $trait for $ty<R> {
            type Output = $ty<R>;
            #[inline(always)]
            fn $method(self, o: $ty<R>) -> $ty<R> {
                $ty(each!(self.0, |r| self.0[r].$method(o.0[r])))
            }
        }
    };
}
registerwise!(Pair, Add, add);
registerwise!(Pair, Sub, sub);
registerwise!(Pair, Mul, mul);
registerwise!(Flags, BitAnd, bitand);
registerwise!(Flags, BitOr, bitor);
registerwise!(Flags, BitXor, bitxor);

impl<const R: usize> Neg for Pair<R> {
    type Output = Pair<R>;
    #[inline(always)]
    fn neg(self) -> Pair<R> {
        Pair(each!(self.0, |r| -self.0[r]))
    }
}

/// `R` registers as one lane type of `8R` lanes, so that the laws (`crate::laws`) run on a
/// body whose nodes are the lanes; the masked compares are `Z8`'s one-instruction ones.
impl<const R: usize> Lane for Pair<R> {
    type Mask = Flags<R>;
    type Ctx = V4;
    #[inline(always)]
    fn ctx(self) -> V4 {
        self.0[0].ctx()
    }
    #[inline(always)]
    fn splat(s: V4, v: f64) -> Self {
        Pair([Z8::splat(s, v); R])
    }
    #[inline(always)]
    fn flag(s: V4, b: bool) -> Flags<R> {
        Flags([Z8::flag(s, b); R])
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Flags<R> {
        Flags(each!([K8::NONE; R], |r| self.0[r].gt(o.0[r])))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Flags<R> {
        Flags(each!([K8::NONE; R], |r| self.0[r].lt(o.0[r])))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Flags<R> {
        Flags(each!([K8::NONE; R], |r| self.0[r].eq(o.0[r])))
    }
    #[inline(always)]
    fn ne(self, o: Self) -> Flags<R> {
        Flags(each!([K8::NONE; R], |r| self.0[r].ne(o.0[r])))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Flags<R> {
        Flags(each!([K8::NONE; R], |r| self.0[r].ge(o.0[r])))
    }
    #[inline(always)]
    fn select(m: Flags<R>, t: Self, f: Self) -> Self {
        Pair(each!(t.0, |r| Z8::select(m.0[r], t.0[r], f.0[r])))
    }
    #[inline(always)]
    fn and_gt(self, m: Flags<R>, o: Self) -> Flags<R> {
        Flags(each!(m.0, |r| self.0[r].and_gt(m.0[r], o.0[r])))
    }
    #[inline(always)]
    fn and_lt(self, m: Flags<R>, o: Self) -> Flags<R> {
        Flags(each!(m.0, |r| self.0[r].and_lt(m.0[r], o.0[r])))
    }
    #[inline(always)]
    fn and_ge(self, m: Flags<R>, o: Self) -> Flags<R> {
        Flags(each!(m.0, |r| self.0[r].and_ge(m.0[r], o.0[r])))
    }
    #[inline(always)]
    fn and_ne(self, m: Flags<R>, o: Self) -> Flags<R> {
        Flags(each!(m.0, |r| self.0[r].and_ne(m.0[r], o.0[r])))
    }
    #[inline(always)]
    fn and_not_gt(self, m: Flags<R>, o: Self) -> Flags<R> {
        Flags(each!(m.0, |r| self.0[r].and_not_gt(m.0[r], o.0[r])))
    }
}

impl<const R: usize> Not for Flags<R> {
    type Output = Flags<R>;
    #[inline(always)]
    fn not(self) -> Flags<R> {
        Flags(each!(self.0, |r| !self.0[r]))
    }
}

impl<const R: usize> Flags<R> {
    /// Lane `i` set where bit `i` of `bits` is.
    #[inline(always)]
    fn from_bits(s: V4, bits: u32) -> Self {
        let mut out = [Z8::flag(s, false); R];
        for (r, k) in out.iter_mut().enumerate() {
            for l in 0..8 {
                Z8::set(k, l, bits >> (8 * r + l) & 1 == 1);
            }
        }
        Flags(out)
    }
    #[inline(always)]
    fn any(self) -> bool {
        let mut any = false;
        for r in 0..R {
            any |= Z8::any(self.0[r]);
        }
        any
    }
}

impl<const R: usize> Pair<R> {
    /// Lanes that are infinite or NaN.
    #[inline(always)]
    fn non_finite(self) -> Flags<R> {
        Flags(each!([K8::NONE; R], |r| self.0[r].non_finite()))
    }
    /// Lane `i` of the result is lane `p[i]` of `self`.
    #[inline(always)]
    fn permute(self, p: &Permutation<R>) -> Self {
        Pair(each!(self.0, |r| {
            let (a, b) = p.sources[r];
            Z8::permute2(self.0[a], self.0[b], p.index[r])
        }))
    }
    /// The first `xs.len()` lanes from `xs`, zeros after.
    #[inline(always)]
    fn load(s: V4, xs: &[f64]) -> Self {
        let mut lanes = [0.0; MAX_NODES];
        lanes[..xs.len()].copy_from_slice(xs);
        let mut out = [Z8::splat(s, 0.0); R];
        for (r, z) in out.iter_mut().enumerate() {
            *z = Z8::from_array(s, lanes[8 * r..8 * r + 8].try_into().expect("8 lanes"));
        }
        Pair(out)
    }
    /// The lanes, in order (the first `8R` of the array).
    #[inline(always)]
    fn lanes(self) -> [f64; MAX_NODES] {
        let mut lanes = [0.0; MAX_NODES];
        for (r, z) in self.0.iter().enumerate() {
            lanes[8 * r..8 * r + 8].copy_from_slice(&z.to_array());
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

/// A lane permutation of `R` registers: register `r` of the result is drawn from registers
/// `sources[r]` (a pair, possibly the same one twice) by the index vector `index[r]` (0–7 the
/// first, 8–15 the second).
#[derive(Clone, Copy)]
struct Permutation<const R: usize> {
    sources: [(usize, usize); R],
    index: [__m512i; R],
}

impl<const R: usize> Permutation<R> {
    /// The permutation that gives lane `g` the lane `to[g]`; each lane's source must lie in
    /// register `(g / 8 + shift) mod R` or the register after it (`shift` is 0 for `next`,
    /// `R - 1` for `prev`).
    fn new(to: &[u64; MAX_NODES], shift: usize) -> Self {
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
}

/// A body's rows in lanes.
#[derive(Clone, Copy)]
struct Body<const R: usize> {
    x: Pair<R>,
    v: Pair<R>,
    movements: Pair<R>,
    friction: Pair<R>,
    viscous: Pair<R>,
    muscle: Pair<R>,
    drive: Pair<R>,
}

/// Which lanes are driven, as masks.
#[derive(Clone, Copy)]
struct Nodes<const R: usize> {
    /// Lanes driven by at least one drive.
    driven: Flags<R>,
}

/// The per-lane coefficients, broadcast.
#[derive(Clone, Copy)]
struct Broadcast<const R: usize> {
    s: V4,
    h: Pair<R>,
    two_zeta: Pair<R>,
    neg_beta: Pair<R>,
    limit: Pair<R>,
    band: Band<Pair<R>>,
    stick: bool,
}

/// What one step gives.
struct Stepped<const R: usize> {
    body: Body<R>,
    at_rest: bool,
    /// The new state has a non-finite entry.
    suspect: bool,
}

/// The compact path for one body's shape, if it applies on this CPU.
#[derive(Debug, Clone)]
pub(crate) struct Compact {
    v4: V4,
    n: usize,
    /// No drive: the loop without the drive forces.
    plain: bool,
    /// Bit `i`: node `i` is pinned; is driven; is driven by each drive.
    pinned: u32,
    driven: u32,
    drives: Vec<u32>,
    /// Lane permutations: the lane each lane takes.
    next: [u64; MAX_NODES],
    prev: [u64; MAX_NODES],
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
/// `vectorize`'s AVX-512 function (a closure's body was not, and every intrinsic became a call).
struct Run<'a, const R: usize, const EULER: bool, const MUSCLES: u8, const PLAIN: bool>(Job<'a>);

impl<const R: usize, const EULER: bool, const MUSCLES: u8, const PLAIN: bool> pulp::NullaryFnOnce
    for Run<'_, R, EULER, MUSCLES, PLAIN>
{
    type Output = Ended;
    #[inline(always)]
    fn call(self) -> Ended {
        run_in::<R, EULER, MUSCLES, PLAIN>(self.0)
    }
}

impl Compact {
    /// The compact path for `shape`, if the shape allows it (`ring` or `open`, 2–32 nodes)
    /// and the CPU has AVX-512.
    pub fn new(shape: &Shape) -> Option<Compact> {
        // The link without a muscle (`ring-passive-link`) takes the generic kernel.
        if shape.rigid || shape.passive_link || shape.n > MAX_NODES {
            return None;
        }
        let bits = |flags: &mut dyn Iterator<Item = usize>| flags.fold(0u32, |b, i| b | 1 << i);
        let v4 = V4::try_new()?;
        let n = shape.n;
        let lanes = |f: &dyn Fn(usize) -> usize| -> [u64; MAX_NODES] {
            std::array::from_fn(|i| if i < n { f(i) as u64 } else { i as u64 })
        };
        let ring = shape.ring;
        Some(Compact {
            v4,
            n,
            plain: shape.drive_nodes.is_empty(),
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
        match (self.n.div_ceil(8), self.plain) {
            (1, true) => self.v4.vectorize(Run::<'_, 1, EULER, MUSCLES, true>(job)),
            (2, true) => self.v4.vectorize(Run::<'_, 2, EULER, MUSCLES, true>(job)),
            (3, true) => self.v4.vectorize(Run::<'_, 3, EULER, MUSCLES, true>(job)),
            (_, true) => self.v4.vectorize(Run::<'_, 4, EULER, MUSCLES, true>(job)),
            (1, false) => self.v4.vectorize(Run::<'_, 1, EULER, MUSCLES, false>(job)),
            (2, false) => self.v4.vectorize(Run::<'_, 2, EULER, MUSCLES, false>(job)),
            (3, false) => self.v4.vectorize(Run::<'_, 3, EULER, MUSCLES, false>(job)),
            (_, false) => self.v4.vectorize(Run::<'_, 4, EULER, MUSCLES, false>(job)),
        }
    }
}

/// [`Compact::run`] on `R` registers.
#[inline(always)]
fn run_in<const R: usize, const EULER: bool, const MUSCLES: u8, const PLAIN: bool>(
    job: Job<'_>,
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
    let s = compact.v4;
    let n = compact.n;
    let load = |xs: &[f64]| Pair::<R>::load(s, xs);
    let mut body = Body {
        x: load(&rows.x),
        v: load(&rows.v),
        movements: load(&rows.movements),
        friction: load(&rows.ledger.friction),
        viscous: load(&rows.ledger.viscous),
        muscle: load(&rows.ledger.muscle),
        drive: load(&rows.ledger.drive),
    };
    let nodes = Nodes {
        driven: Flags::<R>::from_bits(s, compact.driven),
    };
    let drive_lanes: Vec<Flags<R>> = compact
        .drives
        .iter()
        .map(|&bits| Flags::<R>::from_bits(s, bits))
        .collect();
    let zero = Pair::<R>::splat(s, 0.0);
    if !PLAIN {
        clock.at(*steps);
    }
    let c = Broadcast {
        s,
        h: Pair::<R>::splat(s, k.h),
        two_zeta: Pair::<R>::splat(s, k.two_zeta),
        neg_beta: Pair::<R>::splat(s, k.neg_beta),
        limit: Pair::<R>::splat(s, k.limit),
        band: pinned_band(s, &k.band, compact.pinned, n),
        stick: k.stick,
    };
    let (next, prev) = (
        Permutation::<R>::new(&compact.next, 0),
        Permutation::<R>::new(&compact.prev, R - 1),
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
    let ended = loop {
        if step_count >= target {
            // The rest test of the state reached: a sliding node settles it; else a pass
            // whose step is thrown away.
            // (A pinned node's velocity is 0.)
            let sliding = body.v.ne(zero).any();
            let at_rest = !sliding
                && step::<R, EULER, MUSCLES, PLAIN>(
                    &c,
                    &next,
                    &prev,
                    &nodes,
                    drive_forces(s, &drive_lanes, clock),
                    &body,
                )
                .at_rest;
            note(&mut rest_since, step_count, at_rest);
            break if stop_at_rest && at_rest {
                Ended::AtRest
            } else {
                Ended::Reached
            };
        }
        let drive = if PLAIN {
            zero
        } else {
            drive_forces(s, &drive_lanes, clock)
        };
        let stepped = step::<R, EULER, MUSCLES, PLAIN>(&c, &next, &prev, &nodes, drive, &body);
        note(&mut rest_since, step_count, stepped.at_rest);
        if stop_at_rest && stepped.at_rest {
            break Ended::AtRest;
        }
        if stepped.suspect {
            let (x, v) = (stepped.body.x.lanes(), stepped.body.v.lanes());
            // Dated by the state that is not finite, one step on.
            let t = time(step_count + 1);
            if let Some(d) = first_non_finite(t, &x[..n], &v[..n]) {
                break Ended::Diverged(d);
            }
        }
        body = stepped.body;
        step_count += 1;
        if !PLAIN {
            clock.step();
        }
    };
    *steps = step_count;
    tally.steps += step_count - start;
    tally.rest_since = rest_since;
    body.x.store(&mut rows.x);
    body.v.store(&mut rows.v);
    body.movements.store(&mut rows.movements);
    body.friction.store(&mut rows.ledger.friction);
    body.viscous.store(&mut rows.ledger.viscous);
    body.muscle.store(&mut rows.ledger.muscle);
    body.drive.store(&mut rows.ledger.drive);
    ended
}

/// The friction band on every lane: `band`, but on the pinned lanes (bits of `pinned`) static
/// limits of `±∞`, which hold a node at rest whatever its force.
#[inline(always)]
fn pinned_band<const R: usize>(s: V4, band: &Band<f64>, pinned: u32, n: usize) -> Band<Pair<R>> {
    let lanes = |pin: f64, free: f64| -> Pair<R> {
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

/// The drive force on every lane at the clock's step: each drive's value added, in the model's
/// order, on its nodes (`FixedStep::pass`). A function, not a closure, so that it is compiled
/// inside the AVX-512 function.
#[inline(always)]
fn drive_forces<const R: usize>(s: V4, lanes: &[Flags<R>], clock: &Clock) -> Pair<R> {
    let mut f = Pair::<R>::splat(s, 0.0);
    for (lanes, p) in lanes.iter().zip(clock.phasors()) {
        f = Pair::select(*lanes, f + Pair::splat(s, p.cos), f);
    }
    f
}

/// One step of the body in lanes: `kernel::step`'s operations, lane by lane, the laws being
/// `crate::laws`'s on `R` registers. Unless `PLAIN`, `nodes` says which lanes are pinned and
/// driven, and `drive` is the drive force on each lane.
#[inline(always)]
fn step<const R: usize, const EULER: bool, const MUSCLES: u8, const PLAIN: bool>(
    c: &Broadcast<R>,
    next: &Permutation<R>,
    prev: &Permutation<R>,
    nodes: &Nodes<R>,
    drive: Pair<R>,
    body: &Body<R>,
) -> Stepped<R> {
    let zero = Pair::<R>::splat(c.s, 0.0);
    let (x, v) = (body.x, body.v);
    // Segment j in lane j: tension, damper force and muscle tension (`kernel::segment`).
    let rate = v.permute(next) - v;
    let (mut tension, damper) = laws::segment(x.permute(next) - x, rate, c.two_zeta);
    let mut u = zero;
    if MUSCLES == muscles::FEEDBACK {
        u = laws::clamp(laws::feedback_command(c.neg_beta, rate), c.limit);
        tension = tension + u;
    }
    // Node i's force: T_i - T_{i-1}, the tail's previous segment being the link.
    let mut f = tension - tension.permute(prev);
    if !PLAIN {
        // Only driven nodes get the sum (`+ 0` would turn a -0 into +0).
        f = Pair::select(nodes.driven, f + drive, f);
    }
    let m = laws::motion(v);
    // (Pinned lanes: held, `ẍ = +0`, by their infinite band.)
    let fr = laws::friction(&c.band, &m, f);
    let at_rest = !fr.sliding().any();
    let raw = v + c.h * fr.a;
    // Without friction nothing stops a node (a loop-invariant branch).
    let v_new = if c.stick {
        Pair::select(laws::stops_sliding(&m, raw), zero, raw)
    } else {
        raw
    };
    let x_new = x + c.h * if EULER { v } else { v_new };
    // As the kernel's probe: semi-implicit Euler's x' is finite only if ẋ' is.
    let suspect = if EULER {
        (x_new.non_finite() | v_new.non_finite()).any()
    } else {
        x_new.non_finite().any()
    };
    // Starts are rare: the counts are touched only on a step that has one.
    let started = laws::starts(&m, v_new);
    let movements = if started.any() {
        Pair::select(
            started,
            body.movements + Pair::splat(c.s, 1.0),
            body.movements,
        )
    } else {
        body.movements
    };
    // Every power with the step's `ẋ + ẋ'`; friction's impulse `ẋ' - ẋ - hF` (`advance_node`).
    let sum = v + v_new;
    let friction = body.friction - ((v_new - v) - c.h * f) * sum;
    // Segment ledgers (`SegmentLedger::add`): rate = head's sum - tail's sum.
    let rate = sum.permute(next) - sum;
    let viscous = body.viscous + damper * rate;
    let muscle = if MUSCLES == muscles::FEEDBACK {
        body.muscle - u * rate
    } else {
        body.muscle
    };
    // An undriven lane adds `+0 · sum = ±0` to its `+0`: it stays `+0`, as the kernel leaves
    // it (a sum that is not finite is never taken: the step is a divergence).
    let drive = if PLAIN {
        body.drive
    } else {
        body.drive + drive * sum
    };
    Stepped {
        body: Body {
            x: x_new,
            v: v_new,
            movements,
            friction,
            viscous,
            muscle,
            drive,
        },
        at_rest,
        suspect,
    }
}

/// One register as an eight-lane type, for the test that pits every lane type against the laws
/// (`crate::laws`).
#[cfg(test)]
pub(crate) type OneRegister = Pair<1>;

#[cfg(test)]
impl crate::simd::Eight for Pair<1> {
    fn available() -> Option<V4> {
        V4::try_new()
    }
    fn from_array(s: V4, lanes: [f64; 8]) -> Self {
        Pair([Z8::from_array(s, lanes)])
    }
    fn to_array(self) -> [f64; 8] {
        self.0[0].to_array()
    }
    fn is_nan(self) -> Flags<1> {
        Flags([self.0[0].is_nan()])
    }
    fn non_finite(self) -> Flags<1> {
        Flags([self.0[0].non_finite()])
    }
    fn any(m: Flags<1>) -> bool {
        m.any()
    }
    fn get(m: Flags<1>, l: usize) -> bool {
        Z8::get(m.0[0], l)
    }
    fn set(m: &mut Flags<1>, l: usize, flag: bool) {
        Z8::set(&mut m.0[0], l, flag);
    }
    fn vectorize<T>(s: V4, f: impl FnOnce() -> T) -> T {
        s.vectorize(f)
    }
}
