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
//! are the kernel's to the bit (the batched engine's property test, which runs the generic
//! kernel on eight-lane arrays, compares against this path whenever it applies).

use crate::integrator::first_non_finite;
use crate::kernel::{Coefficients, Rows, Shape, muscles};
use crate::ledger::Tally;
use pulp::x86::V4;
use pulp::{Simd, b8, cast, f64x8};
use std::arch::x86_64::{__m512i, _CMP_GE_OQ, _CMP_GT_OQ, _CMP_LT_OQ, _CMP_NEQ_UQ, _CMP_NGT_UQ};

/// The largest body this path takes.
pub(crate) const MAX_NODES: usize = 16;

/// Sixteen lanes in two registers.
#[derive(Clone, Copy)]
struct Pair {
    lo: f64x8,
    hi: f64x8,
}

/// Sixteen lane flags.
#[derive(Clone, Copy)]
struct Flags {
    lo: b8,
    hi: b8,
}

impl Flags {
    #[inline(always)]
    fn or(self, o: Flags) -> Flags {
        Flags {
            lo: b8(self.lo.0 | o.lo.0),
            hi: b8(self.hi.0 | o.hi.0),
        }
    }
    #[inline(always)]
    fn not(self) -> Flags {
        Flags {
            lo: b8(!self.lo.0),
            hi: b8(!self.hi.0),
        }
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.lo.0 != 0 || self.hi.0 != 0
    }
}

/// The lane-wise operations, on a [`V4`] token.
#[derive(Clone, Copy)]
struct Ops(V4);

impl Ops {
    #[inline(always)]
    fn splat(self, v: f64) -> Pair {
        let r = self.0.splat_f64s(v);
        Pair { lo: r, hi: r }
    }
    #[inline(always)]
    fn add(self, a: Pair, b: Pair) -> Pair {
        Pair {
            lo: self.0.add_f64s(a.lo, b.lo),
            hi: self.0.add_f64s(a.hi, b.hi),
        }
    }
    #[inline(always)]
    fn sub(self, a: Pair, b: Pair) -> Pair {
        Pair {
            lo: self.0.sub_f64s(a.lo, b.lo),
            hi: self.0.sub_f64s(a.hi, b.hi),
        }
    }
    #[inline(always)]
    fn mul(self, a: Pair, b: Pair) -> Pair {
        Pair {
            lo: self.0.mul_f64s(a.lo, b.lo),
            hi: self.0.mul_f64s(a.hi, b.hi),
        }
    }
    #[inline(always)]
    fn gt(self, a: Pair, b: Pair) -> Flags {
        Flags {
            lo: self.0.cmp_gt_f64x8(a.lo, b.lo),
            hi: self.0.cmp_gt_f64x8(a.hi, b.hi),
        }
    }
    #[inline(always)]
    fn lt(self, a: Pair, b: Pair) -> Flags {
        Flags {
            lo: self.0.cmp_lt_f64x8(a.lo, b.lo),
            hi: self.0.cmp_lt_f64x8(a.hi, b.hi),
        }
    }
    #[inline(always)]
    fn eq(self, a: Pair, b: Pair) -> Flags {
        Flags {
            lo: self.0.cmp_eq_f64x8(a.lo, b.lo),
            hi: self.0.cmp_eq_f64x8(a.hi, b.hi),
        }
    }
    /// `a != b` as Rust has it (true with a NaN).
    #[inline(always)]
    fn ne(self, a: Pair, b: Pair) -> Flags {
        self.eq(a, b).not()
    }
    /// `m & (a op b)` in one instruction per register, `OP` one of `std::arch`'s `_CMP_*`
    /// predicates (ordered `>`, `<`, `==` as Rust's; `_CMP_NEQ_UQ` as Rust's `!=`).
    #[inline(always)]
    fn masked<const OP: i32>(self, m: Flags, a: Pair, b: Pair) -> Flags {
        let f = self.0.avx512f;
        Flags {
            lo: b8(f._mm512_mask_cmp_pd_mask::<OP>(m.lo.0, cast(a.lo), cast(b.lo))),
            hi: b8(f._mm512_mask_cmp_pd_mask::<OP>(m.hi.0, cast(a.hi), cast(b.hi))),
        }
    }
    #[inline(always)]
    fn select(self, m: Flags, t: Pair, f: Pair) -> Pair {
        Pair {
            lo: self.0.select_f64x8(m.lo, t.lo, f.lo),
            hi: self.0.select_f64x8(m.hi, t.hi, f.hi),
        }
    }
    /// Lanes that are infinite or NaN.
    #[inline(always)]
    fn non_finite(self, a: Pair) -> Flags {
        // fpclass 0x99: quiet NaN, signalling NaN, +inf, -inf.
        let dq = self.0.avx512dq;
        Flags {
            lo: b8(dq._mm512_fpclass_pd_mask::<0x99>(cast(a.lo))),
            hi: b8(dq._mm512_fpclass_pd_mask::<0x99>(cast(a.hi))),
        }
    }
    /// Lane `i` of the result is lane `idx[i]` of `a` (0–15 across both registers).
    #[inline(always)]
    fn permute(self, a: Pair, idx: &[__m512i; 2]) -> Pair {
        let f = self.0.avx512f;
        let (lo, hi) = (cast(a.lo), cast(a.hi));
        Pair {
            lo: cast(f._mm512_permutex2var_pd(lo, idx[0], hi)),
            hi: cast(f._mm512_permutex2var_pd(lo, idx[1], hi)),
        }
    }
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
        let ops = Ops(self.v4);
        let n = self.n;
        let load = |xs: &[f64]| -> Pair {
            let mut lanes = [0.0; MAX_NODES];
            lanes[..xs.len()].copy_from_slice(xs);
            Pair {
                lo: cast::<[f64; 8], f64x8>(lanes[..8].try_into().expect("8 lanes")),
                hi: cast::<[f64; 8], f64x8>(lanes[8..].try_into().expect("8 lanes")),
            }
        };
        let mut body = Body {
            x: load(&rows.x),
            v: load(&rows.v),
            movements: load(&rows.movements),
            friction: load(&rows.ledger.friction),
            viscous: load(&rows.ledger.viscous),
            muscle: load(&rows.ledger.muscle),
        };
        let c = Broadcast {
            h: ops.splat(k.h),
            two_zeta: ops.splat(k.two_zeta),
            neg_beta: ops.splat(k.neg_beta),
            limit: ops.splat(k.limit),
            forward_static: ops.splat(k.forward_static),
            neg_backward_static: ops.splat(k.neg_backward_static),
            neg_forward_kinetic: ops.splat(k.neg_forward_kinetic),
            backward_kinetic: ops.splat(k.backward_kinetic),
            stick: k.stick,
        };
        let index = |idx: &[u64; MAX_NODES]| -> [__m512i; 2] {
            [
                cast::<[u64; 8], __m512i>(idx[..8].try_into().expect("8 lanes")),
                cast::<[u64; 8], __m512i>(idx[8..].try_into().expect("8 lanes")),
            ]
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
                let zero = ops.splat(0.0);
                let at_rest = !ops.ne(body.v, zero).any()
                    && step::<EULER, MUSCLES>(ops, &c, &next, &prev, &body).at_rest;
                note(&mut rest_since, step_count, at_rest);
                break if stop_at_rest && at_rest {
                    Ended::AtRest
                } else {
                    Ended::Reached
                };
            }
            let s = step::<EULER, MUSCLES>(ops, &c, &next, &prev, &body);
            note(&mut rest_since, step_count, s.at_rest);
            if stop_at_rest && s.at_rest {
                break Ended::AtRest;
            }
            if s.suspect {
                let lanes = |p: Pair| -> Vec<f64> {
                    let (lo, hi): ([f64; 8], [f64; 8]) = (cast(p.lo), cast(p.hi));
                    lo.iter().chain(&hi).take(n).copied().collect()
                };
                let t = time(step_count);
                if let Some(d) = first_non_finite(t, &lanes(s.body.x), &lanes(s.body.v)) {
                    break Ended::Diverged(d);
                }
            }
            body = s.body;
            step_count += 1;
        };
        *steps = step_count;
        tally.steps += step_count - start;
        tally.rest_since = rest_since;
        let store = |p: Pair, xs: &mut [f64]| {
            let (lo, hi): ([f64; 8], [f64; 8]) = (cast(p.lo), cast(p.hi));
            for (x, &l) in xs.iter_mut().zip(lo.iter().chain(&hi)) {
                *x = l;
            }
        };
        store(body.x, &mut rows.x);
        store(body.v, &mut rows.v);
        store(body.movements, &mut rows.movements);
        store(body.friction, &mut rows.ledger.friction);
        store(body.viscous, &mut rows.ledger.viscous);
        store(body.muscle, &mut rows.ledger.muscle);
        ended
    }
}

/// One step of the body in lanes: `kernel::step`'s operations, lane by lane.
#[inline(always)]
fn step<const EULER: bool, const MUSCLES: u8>(
    ops: Ops,
    c: &Broadcast,
    next: &[__m512i; 2],
    prev: &[__m512i; 2],
    body: &Body,
) -> Stepped {
    let zero = ops.splat(0.0);
    let (x, v) = (body.x, body.v);
    // Segment j in lane j: tension, damper force and muscle tension (`kernel::segment`).
    let rate = ops.sub(ops.permute(v, next), v);
    let damper = ops.mul(c.two_zeta, rate);
    let mut tension = ops.add(ops.sub(ops.permute(x, next), x), damper);
    let mut u = zero;
    if MUSCLES == muscles::FEEDBACK {
        let raw = ops.mul(c.neg_beta, rate);
        let clamped = ops.select(
            ops.lt(raw, zero),
            zero,
            ops.select(ops.gt(raw, c.limit), c.limit, raw),
        );
        u = clamped;
        tension = ops.add(tension, u);
    }
    // Node i's force: T_i - T_{i-1}, the tail's previous segment being the link.
    let f = ops.sub(tension, ops.permute(tension, prev));
    // Motion, friction table, stick rule and update (`Lane::table`, `advance_node`).
    // The state is finite, so `v` is 0 or of one sign: each case is its own compare, and the
    // masks combine by masked compares, so that the logic stays in mask registers.
    let forward = ops.gt(v, zero);
    let backward = ops.lt(v, zero);
    let rest = ops.eq(v, zero);
    let fwd = forward.or(ops.masked::<_CMP_GT_OQ>(rest, f, c.forward_static));
    let bwd = backward.or(ops.masked::<_CMP_LT_OQ>(rest, f, c.neg_backward_static));
    let a = ops.select(
        fwd,
        ops.add(f, c.neg_forward_kinetic),
        ops.select(bwd, ops.add(f, c.backward_kinetic), zero),
    );
    let at_rest = !fwd.or(bwd).any();
    let raw = ops.add(v, ops.mul(c.h, a));
    // Without friction nothing stops a node (a loop-invariant branch).
    let v_new = if c.stick {
        // The kernel's `raw == 0 || (raw > 0) != forward`: sliding forward and
        // `!(raw > 0)` (a NaN stops), or backward and `raw >= 0` (a NaN does not).
        let stops = ops
            .masked::<_CMP_NGT_UQ>(forward, raw, zero)
            .or(ops.masked::<_CMP_GE_OQ>(backward, raw, zero));
        ops.select(stops, zero, raw)
    } else {
        raw
    };
    let x_new = ops.add(x, ops.mul(c.h, if EULER { v } else { v_new }));
    // As the kernel's probe: semi-implicit Euler's x' is finite only if ẋ' is.
    let suspect = if EULER {
        ops.non_finite(x_new).or(ops.non_finite(v_new)).any()
    } else {
        ops.non_finite(x_new).any()
    };
    // Starts are rare: the counts are touched only on a step that has one.
    let started = ops.masked::<_CMP_NEQ_UQ>(rest, v_new, zero);
    let movements = if started.any() {
        ops.select(
            started,
            ops.add(body.movements, ops.splat(1.0)),
            body.movements,
        )
    } else {
        body.movements
    };
    let sum = ops.add(v, v_new);
    let friction = ops.sub(
        body.friction,
        ops.mul(ops.sub(ops.sub(v_new, v), ops.mul(c.h, f)), sum),
    );
    // Segment ledgers (`SegmentLedger::add`): rate = head's sum - tail's sum.
    let rate = ops.sub(ops.permute(sum, next), sum);
    let viscous = ops.add(body.viscous, ops.mul(damper, rate));
    let muscle = if MUSCLES == muscles::FEEDBACK {
        ops.sub(body.muscle, ops.mul(u, rate))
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
