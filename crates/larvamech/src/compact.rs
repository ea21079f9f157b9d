//! One body with its nodes in the lanes of two AVX-512 registers: the fixed step of
//! `src/kernel.rs` for the common body (`ring` or `open`, 2–16 nodes, nothing pinned or driven,
//! passive or strain-rate feedback), where a step is a few dozen vector instructions and the
//! whole run between two samples stays in registers.
//!
//! Node `i` is lane `i` of the pair of registers (lanes `N..16` are padding that stays zero).
//! The ring's stencil is two lane permutations: `next` (lane `i` gets lane `i + 1`, the head
//! gets the tail for a `ring`, itself for `open`) and `prev` (lane `i` gets lane `i - 1`, the
//! tail gets the head). With them, segment `j` lives in lane `j`: an `open` body's missing link
//! joins the head to itself, so its tension is exactly `+0`, which is what the kernel uses for
//! it. Padding lanes point at themselves and feel no force.
//!
//! Every lane does exactly the operations of [`kernel::step`](crate::kernel) on its node and
//! segment, in the same order, and the ledger is kept per node and segment as there: the results
//! are the kernel's to the bit (`integrator::tests` compares the two paths). The registers are
//! the batch's AVX-512 lane type ([`Z8`], `src/zmm.rs`), two at a time.

use crate::integrator::first_non_finite;
use crate::kernel::{Coefficients, Lane, Rows, Shape, muscles};
use crate::lanes::Eight;
use crate::ledger::Tally;
use crate::zmm::{K8, Z8};
use pulp::x86::V4;
use std::arch::x86_64::{_CMP_GE_OQ, _CMP_GT_OQ, _CMP_LT_OQ, _CMP_NEQ_UQ, _CMP_NGT_UQ};
use std::ops::{Add, BitAnd, BitOr, Mul, Not, Sub};

/// The largest body this path takes.
pub(crate) const MAX_NODES: usize = 16;

/// Sixteen lanes in two registers.
#[derive(Clone, Copy)]
struct Pair {
    lo: Z8,
    hi: Z8,
}

/// Sixteen lane flags in two mask registers.
#[derive(Clone, Copy)]
struct Flags {
    lo: K8,
    hi: K8,
}

macro_rules! pairwise {
    ($ty:ident, $trait:ident, $method:ident) => {
        impl $trait for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $method(self, o: $ty) -> $ty {
                $ty {
                    lo: self.lo.$method(o.lo),
                    hi: self.hi.$method(o.hi),
                }
            }
        }
    };
}
pairwise!(Pair, Add, add);
pairwise!(Pair, Sub, sub);
pairwise!(Pair, Mul, mul);
pairwise!(Flags, BitAnd, bitand);
pairwise!(Flags, BitOr, bitor);

impl Not for Flags {
    type Output = Flags;
    #[inline(always)]
    fn not(self) -> Flags {
        Flags {
            lo: !self.lo,
            hi: !self.hi,
        }
    }
}

impl Flags {
    #[inline(always)]
    fn any(self) -> bool {
        Z8::any(self.lo) || Z8::any(self.hi)
    }
}

/// Each register of a pair through `f` (compares: a pair of values to a pair of flags).
macro_rules! both {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let (a, b) = ($a, $b);
        Flags {
            lo: {
                let ($x, $y) = (a.lo, b.lo);
                $e
            },
            hi: {
                let ($x, $y) = (a.hi, b.hi);
                $e
            },
        }
    }};
}

impl Pair {
    #[inline(always)]
    fn splat(s: V4, v: f64) -> Pair {
        let r = Z8::splat(s, v);
        Pair { lo: r, hi: r }
    }
    #[inline(always)]
    fn gt(self, o: Pair) -> Flags {
        both!(self, o, |a, b| a.gt(b))
    }
    #[inline(always)]
    fn lt(self, o: Pair) -> Flags {
        both!(self, o, |a, b| a.lt(b))
    }
    #[inline(always)]
    fn eq(self, o: Pair) -> Flags {
        both!(self, o, |a, b| a.eq(b))
    }
    /// `m & (self OP o)` (`Z8::masked`).
    #[inline(always)]
    fn masked<const OP: i32>(self, m: Flags, o: Pair) -> Flags {
        Flags {
            lo: self.lo.masked::<OP>(m.lo, o.lo),
            hi: self.hi.masked::<OP>(m.hi, o.hi),
        }
    }
    #[inline(always)]
    fn select(m: Flags, t: Pair, f: Pair) -> Pair {
        Pair {
            lo: Z8::select(m.lo, t.lo, f.lo),
            hi: Z8::select(m.hi, t.hi, f.hi),
        }
    }
    /// Lanes that are infinite or NaN.
    #[inline(always)]
    fn non_finite(self) -> Flags {
        Flags {
            lo: self.lo.non_finite(),
            hi: self.hi.non_finite(),
        }
    }
    /// Lane `i` of the result is lane `idx[i]` of `self` (0–15 across both registers).
    #[inline(always)]
    fn permute(self, idx: &Permutation) -> Pair {
        Pair {
            lo: Z8::permute2(self.lo, self.hi, idx.lo),
            hi: Z8::permute2(self.lo, self.hi, idx.hi),
        }
    }
    /// The first `xs.len()` lanes from `xs`, zeros after.
    #[inline(always)]
    fn load(s: V4, xs: &[f64]) -> Pair {
        let mut lanes = [0.0; MAX_NODES];
        lanes[..xs.len()].copy_from_slice(xs);
        let (lo, hi) = lanes.split_at(8);
        Pair {
            lo: Z8::from_array(s, lo.try_into().expect("8 lanes")),
            hi: Z8::from_array(s, hi.try_into().expect("8 lanes")),
        }
    }
    /// The lanes, in order.
    #[inline(always)]
    fn lanes(self) -> [f64; MAX_NODES] {
        let (lo, hi) = (self.lo.to_array(), self.hi.to_array());
        std::array::from_fn(|i| if i < 8 { lo[i] } else { hi[i - 8] })
    }
    /// The first `xs.len()` lanes into `xs`.
    #[inline(always)]
    fn store(self, xs: &mut [f64]) {
        let n = xs.len();
        xs.copy_from_slice(&self.lanes()[..n]);
    }
}

/// A lane permutation of a pair: the index vector of each register.
#[derive(Clone, Copy)]
struct Permutation {
    lo: std::arch::x86_64::__m512i,
    hi: std::arch::x86_64::__m512i,
}

/// A body's rows in lanes.
#[derive(Clone, Copy)]
struct Body {
    x: Pair,
    v: Pair,
    movements: Pair,
    friction: Pair,
    viscous: Pair,
    muscle: Pair,
}

/// The per-lane coefficients, broadcast.
#[derive(Clone, Copy)]
struct Broadcast {
    s: V4,
    h: Pair,
    two_zeta: Pair,
    neg_beta: Pair,
    limit: Pair,
    forward_static: Pair,
    neg_backward_static: Pair,
    neg_forward_kinetic: Pair,
    backward_kinetic: Pair,
    stick: bool,
}

/// What one step gives.
struct Stepped {
    body: Body,
    at_rest: bool,
    /// The new state has a non-finite entry.
    suspect: bool,
}

/// The compact path for one body's shape, if it applies on this CPU.
#[derive(Debug, Clone)]
pub(crate) struct Compact {
    v4: V4,
    n: usize,
    /// Lane permutations, as 16 indices into the register pair.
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

impl Compact {
    /// The compact path for `shape`, if the shape allows it (`ring` or `open`, 2–16 nodes,
    /// nothing pinned or driven) and the CPU has AVX-512.
    pub fn new(shape: &Shape) -> Option<Compact> {
        if !shape.plain || shape.rigid || shape.n > MAX_NODES {
            return None;
        }
        let v4 = V4::try_new()?;
        let n = shape.n;
        let lanes = |f: &dyn Fn(usize) -> usize| -> [u64; MAX_NODES] {
            std::array::from_fn(|i| if i < n { f(i) as u64 } else { i as u64 })
        };
        let ring = shape.ring;
        Some(Compact {
            v4,
            n,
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
    /// `rows` and `steps` are left at the last state taken.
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
    ) -> Ended {
        self.v4.vectorize(
            #[inline(always)]
            || self.run_in::<EULER, MUSCLES>(k, rows, origin, steps, target, stop_at_rest, tally),
        )
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn run_in<const EULER: bool, const MUSCLES: u8>(
        &self,
        k: &Coefficients<f64>,
        rows: &mut Rows<f64>,
        origin: f64,
        steps: &mut u64,
        target: u64,
        stop_at_rest: bool,
        tally: &mut Tally,
    ) -> Ended {
        let s = self.v4;
        let n = self.n;
        let load = |xs: &[f64]| Pair::load(s, xs);
        let mut body = Body {
            x: load(&rows.x),
            v: load(&rows.v),
            movements: load(&rows.movements),
            friction: load(&rows.ledger.friction),
            viscous: load(&rows.ledger.viscous),
            muscle: load(&rows.ledger.muscle),
        };
        let c = Broadcast {
            s,
            h: Pair::splat(s, k.h),
            two_zeta: Pair::splat(s, k.two_zeta),
            neg_beta: Pair::splat(s, k.neg_beta),
            limit: Pair::splat(s, k.limit),
            forward_static: Pair::splat(s, k.forward_static),
            neg_backward_static: Pair::splat(s, k.neg_backward_static),
            neg_forward_kinetic: Pair::splat(s, k.neg_forward_kinetic),
            backward_kinetic: Pair::splat(s, k.backward_kinetic),
            stick: k.stick,
        };
        let index = |idx: &[u64; MAX_NODES]| -> Permutation {
            let (lo, hi) = idx.split_at(8);
            let lo: [u64; 8] = lo.try_into().expect("8 lanes");
            let hi: [u64; 8] = hi.try_into().expect("8 lanes");
            Permutation {
                lo: pulp::cast(lo),
                hi: pulp::cast(hi),
            }
        };
        let (next, prev) = (index(&self.next), index(&self.prev));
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
                let zero = Pair::splat(s, 0.0);
                let sliding = (!body.v.eq(zero)).any();
                let at_rest = !sliding && step::<EULER, MUSCLES>(&c, &next, &prev, &body).at_rest;
                note(&mut rest_since, step_count, at_rest);
                break if stop_at_rest && at_rest {
                    Ended::AtRest
                } else {
                    Ended::Reached
                };
            }
            let stepped = step::<EULER, MUSCLES>(&c, &next, &prev, &body);
            note(&mut rest_since, step_count, stepped.at_rest);
            if stop_at_rest && stepped.at_rest {
                break Ended::AtRest;
            }
            if stepped.suspect {
                let (x, v) = (stepped.body.x.lanes(), stepped.body.v.lanes());
                let t = time(step_count);
                if let Some(d) = first_non_finite(t, &x[..n], &v[..n]) {
                    break Ended::Diverged(d);
                }
            }
            body = stepped.body;
            step_count += 1;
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
        ended
    }
}

/// One step of the body in lanes: `kernel::step`'s operations, lane by lane.
#[inline(always)]
fn step<const EULER: bool, const MUSCLES: u8>(
    c: &Broadcast,
    next: &Permutation,
    prev: &Permutation,
    body: &Body,
) -> Stepped {
    let zero = Pair::splat(c.s, 0.0);
    let (x, v) = (body.x, body.v);
    // Segment j in lane j: tension, damper force and muscle tension (`kernel::segment`).
    let rate = v.permute(next) - v;
    let damper = c.two_zeta * rate;
    let mut tension = (x.permute(next) - x) + damper;
    let mut u = zero;
    if MUSCLES == muscles::FEEDBACK {
        let raw = c.neg_beta * rate;
        u = Pair::select(
            raw.lt(zero),
            zero,
            Pair::select(raw.gt(c.limit), c.limit, raw),
        );
        tension = tension + u;
    }
    // Node i's force: T_i - T_{i-1}, the tail's previous segment being the link.
    let f = tension - tension.permute(prev);
    // Motion and friction table as `Z8`'s (`zmm.rs`): the state is finite, so `v` is 0 or of
    // one sign, and the masks combine by masked compares.
    let forward = v.gt(zero);
    let backward = v.lt(zero);
    let rest = v.eq(zero);
    let fwd = forward | f.masked::<_CMP_GT_OQ>(rest, c.forward_static);
    let bwd = backward | f.masked::<_CMP_LT_OQ>(rest, c.neg_backward_static);
    let a = Pair::select(
        fwd,
        f + c.neg_forward_kinetic,
        Pair::select(bwd, f + c.backward_kinetic, zero),
    );
    let at_rest = !(fwd | bwd).any();
    let raw = v + c.h * a;
    // Without friction nothing stops a node (a loop-invariant branch).
    let v_new = if c.stick {
        // The kernel's `raw == 0 || (raw > 0) != forward`: sliding forward and
        // `!(raw > 0)` (a NaN stops), or backward and `raw >= 0` (a NaN does not).
        let stops =
            raw.masked::<_CMP_NGT_UQ>(forward, zero) | raw.masked::<_CMP_GE_OQ>(backward, zero);
        Pair::select(stops, zero, raw)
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
    let started = v_new.masked::<_CMP_NEQ_UQ>(rest, zero);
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
    Stepped {
        body: Body {
            x: x_new,
            v: v_new,
            movements,
            friction,
            viscous,
            muscle,
        },
        at_rest,
        suspect,
    }
}
