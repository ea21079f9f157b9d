//! The laws of the model, each written once, generic over the lane type (docs/model.md §2, §4,
//! §5).
//!
//! Every path calls these functions: the one-body fixed step on `f64`, the batch on eight-lane
//! arrays ([`F8`](crate::simd::F8)) or AVX-512 registers (`Z8`), the compact one-body path on
//! registers whose lanes are a body's nodes, and the exact integrator where it evaluates the same
//! law (the segment force, the friction table of a node at rest, the muscle clamp). A lane type
//! supplies only primitive operations ([`Lane`]: arithmetic, compares, masked compares,
//! selects), so that the AVX-512 types keep their one-instruction masked compares while the
//! decisions below are made in one place. `tests` pits every lane type against the documented
//! table at the band edges and one ulp either side.
//!
//! The laws:
//!
//! * [`segment`] — the segment force of Eq. 4 (docs/model.md §2): spring plus damper, `s + 2ζ ṡ`;
//! * [`feedback_command`] and [`clamp`] — the strain-rate feedback command `-β ṡ` and the muscle
//!   clamp of Eq. 7 into `[0, d]` (a NaN stays NaN, so that a divergence is caught);
//! * [`motion`] and [`friction`] — the friction table of Eq. 5 (docs/model.md §2);
//! * [`stops`] — the stick rule (docs/model.md §4);
//! * [`starts`] — the movement-start rule (docs/model.md §5);
//! * [`drive`] — the sinusoidal drive `F cos(ωt + φ)` (docs/model.md §2), exact at its anchors
//!   and turned by `ωh` between them.

pub(crate) mod drive;

use crate::simd::Lane;

/// The four numbers of the friction table (docs/model.md §2), one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Band<L> {
    /// Static limit against forward motion, `γ_fb γ`.
    pub forward_static: L,
    /// Minus the static limit against backward motion, `-γ`.
    pub neg_backward_static: L,
    /// Friction while sliding forward, `-γ_fb γ_ks γ`.
    pub neg_forward_kinetic: L,
    /// Friction while sliding backward, `γ_ks γ`.
    pub backward_kinetic: L,
}

impl Band<f64> {
    /// The band of friction parameters `γ, γ_fb, γ_ks` (already validated).
    pub fn of(p: crate::FrictionParams) -> Self {
        let crate::FrictionParams {
            gamma,
            gamma_fb,
            gamma_ks,
        } = p;
        Band {
            forward_static: gamma_fb * gamma,
            neg_backward_static: -gamma,
            neg_forward_kinetic: -(gamma_fb * gamma_ks * gamma),
            backward_kinetic: gamma_ks * gamma,
        }
    }
}

#[cfg(test)]
impl<L: Lane> Band<L> {
    /// Every lane `band` (the lane types' test; the paths build their bands lane by lane).
    #[inline(always)]
    pub fn splat(ctx: L::Ctx, band: &Band<f64>) -> Self {
        Band {
            forward_static: L::splat(ctx, band.forward_static),
            neg_backward_static: L::splat(ctx, band.neg_backward_static),
            neg_forward_kinetic: L::splat(ctx, band.neg_forward_kinetic),
            backward_kinetic: L::splat(ctx, band.backward_kinetic),
        }
    }
}

/// Segment force (Eq. 4): of a segment with strain `s` and strain rate `ṡ`, the tension of its
/// spring and damper `s + 2ζ ṡ` and the damper's part `2ζ ṡ`. A muscle's tension is added to
/// the first by the caller.
#[inline(always)]
pub(crate) fn segment<L: Lane>(strain: L, rate: L, two_zeta: L) -> (L, L) {
    let damper = two_zeta * rate;
    (strain + damper, damper)
}

/// The raw command of strain-rate feedback (Eq. 7), `-β ṡ`, from `-β`.
#[inline(always)]
pub(crate) fn feedback_command<L: Lane>(neg_beta: L, rate: L) -> L {
    neg_beta * rate
}

/// The muscle clamp (Eq. 7): `raw` into `[0, d]`, by comparisons rather than `min`/`max`,
/// which would turn a NaN into a bound and hide a divergence.
#[inline(always)]
pub(crate) fn clamp<L: Lane>(raw: L, limit: L) -> L {
    let zero = L::splat(raw.ctx(), 0.0);
    L::select(raw.lt(zero), zero, L::select(raw.gt(limit), limit, raw))
}

/// Which way a node moves at the start of a step: `v > 0`, `v < 0`, `v == 0`. The state a step
/// starts from is always finite (a step whose result is not is never taken), so exactly one
/// holds.
#[derive(Clone, Copy)]
pub(crate) struct Motion<M> {
    pub forward: M,
    pub backward: M,
    pub rest: M,
}

/// The motion of a node of velocity `v`.
#[inline(always)]
pub(crate) fn motion<L: Lane>(v: L) -> Motion<L::Mask> {
    let zero = L::splat(v.ctx(), 0.0);
    Motion {
        forward: v.gt(zero),
        backward: v.lt(zero),
        rest: v.eq(zero),
    }
}

/// What the friction table says of a node: its acceleration, and which way it slides (neither:
/// held by static friction).
#[derive(Clone, Copy)]
pub(crate) struct Friction<L: Lane> {
    /// `ẍ = F + G`: `F` plus the kinetic force of the way it slides; `0` where it is held
    /// (`G = -F`).
    pub a: L,
    pub forward: L::Mask,
    pub backward: L::Mask,
}

impl<L: Lane> Friction<L> {
    /// Not held by static friction.
    #[inline(always)]
    pub fn sliding(&self) -> L::Mask {
        self.forward | self.backward
    }
}

/// The friction table (Eq. 5, docs/model.md §2) of a node moving as `m` under non-friction force
/// `f`:
///
/// | state | slides | `ẍ` |
/// |---|---|---|
/// | `v > 0`, or `v = 0` and `f > γ_fb γ` | forward | `f - γ_fb γ_ks γ` |
/// | `v < 0`, or `v = 0` and `f < -γ` | backward | `f + γ_ks γ` |
/// | `v = 0` and `-γ ≤ f ≤ γ_fb γ` | no (held) | `0` |
///
/// The two static limits bracket 0, so a resting node cannot break away both ways.
#[inline(always)]
pub(crate) fn friction<L: Lane>(band: &Band<L>, m: &Motion<L::Mask>, f: L) -> Friction<L> {
    // (`#[inline(always)]`: a closure must be compiled inside the vectorised function that runs
    // it, with its instruction set.)
    let forward = L::or_else(
        m.forward,
        #[inline(always)]
        || f.and_gt(m.rest, band.forward_static),
    );
    let backward = L::or_else(
        m.backward,
        #[inline(always)]
        || f.and_lt(m.rest, band.neg_backward_static),
    );
    let a = L::select(
        forward,
        f + band.neg_forward_kinetic,
        L::keep(backward, f + band.backward_kinetic),
    );
    Friction {
        a,
        forward,
        backward,
    }
}

/// [`friction`]'s acceleration for a node that is not at rest (`v ≠ 0`, so it slides the way
/// it moves; `forward` is `v > 0`): `f` plus the kinetic friction of its direction. The same
/// operations on the same numbers as [`friction`] takes for such a node, for a caller that
/// knows no lane of `f` is at rest (the long path's frictionless blocks).
#[inline(always)]
pub(crate) fn kinetic<L: Lane>(band: &Band<L>, forward: L::Mask, f: L) -> L {
    L::select(
        forward,
        f + band.neg_forward_kinetic,
        f + band.backward_kinetic,
    )
}

/// The stick rule (docs/model.md §4) where there is friction: whether a node moving as `m`
/// whose velocity would become `raw` is stopped — it was sliding and `raw` is zero or reversed.
/// Forward: `!(raw > 0)`, so a NaN stops; backward: `raw >= 0`, so a NaN does not.
#[inline(always)]
pub(crate) fn stops_sliding<L: Lane>(m: &Motion<L::Mask>, raw: L) -> L::Mask {
    let zero = L::splat(raw.ctx(), 0.0);
    L::or_else(
        raw.and_not_gt(m.forward, zero),
        #[inline(always)]
        || raw.and_ge(m.backward, zero),
    )
}

/// [`stops_sliding`] on the lanes with friction (`stick`): without friction nothing stops a
/// node.
#[inline(always)]
pub(crate) fn stops<L: Lane>(stick: L::Mask, m: &Motion<L::Mask>, raw: L) -> L::Mask {
    stick & stops_sliding(m, raw)
}

/// The movement-start rule (docs/model.md §5): a node that was at rest starts a movement when
/// its new velocity is not zero.
#[inline(always)]
pub(crate) fn starts<L: Lane>(m: &Motion<L::Mask>, v_new: L) -> L::Mask {
    v_new.and_ne(m.rest, L::splat(v_new.ctx(), 0.0))
}

#[cfg(test)]
mod tests {
    //! Every lane type against the documented laws, at the edges of every band and one ulp
    //! either side.
    use super::*;
    use crate::simd::{Eight, F8, N};

    /// The friction table as docs/model.md §2 writes it, for one node: which way it slides.
    fn documented_table(band: &Band<f64>, v: f64, f: f64) -> (bool, bool) {
        if v > 0.0 {
            (true, false)
        } else if v < 0.0 {
            (false, true)
        } else if f > band.forward_static {
            (true, false)
        } else if f < band.neg_backward_static {
            (false, true)
        } else {
            (false, false)
        }
    }

    fn around(x: f64) -> [f64; 3] {
        [x.next_down(), x, x.next_up()]
    }

    fn bands() -> Vec<Band<f64>> {
        [
            (0.9, 0.4, 0.1),
            (0.9, 0.9, 1.0),
            (0.3, 2.0, 0.0),
            (0.0, 0.9, 0.1),
        ]
        .into_iter()
        .map(|(gamma, gamma_fb, gamma_ks)| {
            Band::of(crate::FrictionParams {
                gamma,
                gamma_fb,
                gamma_ks,
            })
        })
        .collect()
    }

    /// Velocities: one of each motion (and `-0`, which is at rest).
    const VELOCITIES: [f64; 5] = [-1.5, -0.0, 0.0, 1e-300, 2.0];

    /// Forces at and one ulp around every edge of the band and around 0.
    fn forces(band: &Band<f64>) -> Vec<f64> {
        let mut f: Vec<f64> = [band.forward_static, band.neg_backward_static, 0.0, -0.0]
            .into_iter()
            .flat_map(around)
            .collect();
        f.extend([5.0, -5.0]);
        f
    }

    /// Raw velocities at and around zero, and NaN (whose handling the stick rule pins down).
    fn raws() -> Vec<f64> {
        let mut r: Vec<f64> = around(0.0).into_iter().chain(around(-0.0)).collect();
        r.extend([1.0, -1.0, f64::NAN]);
        r
    }

    /// What one lane type gives for eight `(v, f)` pairs: the lanes' accelerations and flags.
    type Eval = Box<dyn Fn(&Band<f64>, [f64; N], [f64; N]) -> [(f64, bool, bool); N]>;
    type Rule = Box<dyn Fn([f64; N], [f64; N]) -> [bool; N]>;
    /// [`kinetic`] on one lane type for eight `(v, f)` pairs (`forward` from `v > 0`).
    type Kinetic = Box<dyn Fn(&Band<f64>, [f64; N], [f64; N]) -> [f64; N]>;

    fn eight<L: Eight + 'static>(ctx: L::Ctx) -> (Eval, Rule, Rule, Rule, Kinetic)
    where
        L::Ctx: 'static,
    {
        let table: Eval = Box::new(move |band, v, f| {
            let b = Band::<L>::splat(ctx, band);
            let fr = friction(&b, &motion(L::from_array(ctx, v)), L::from_array(ctx, f));
            let a = fr.a.to_array();
            std::array::from_fn(|l| (a[l], L::get(fr.forward, l), L::get(fr.backward, l)))
        });
        let stop: Rule = Box::new(move |v, raw| {
            let m = motion(L::from_array(ctx, v));
            let s = stops(L::flag(ctx, true), &m, L::from_array(ctx, raw));
            std::array::from_fn(|l| L::get(s, l))
        });
        let start: Rule = Box::new(move |v, new| {
            let s = starts(&motion(L::from_array(ctx, v)), L::from_array(ctx, new));
            std::array::from_fn(|l| L::get(s, l))
        });
        let clamped: Rule = Box::new(move |raw, limit| {
            let c = clamp(L::from_array(ctx, raw), L::from_array(ctx, limit)).to_array();
            // Compared as bits below: a lane is "true" where it equals the scalar law's.
            std::array::from_fn(|l| c[l].to_bits() == clamp(raw[l], limit[l]).to_bits())
        });
        let moving: Kinetic = Box::new(move |band, v, f| {
            let b = Band::<L>::splat(ctx, band);
            let v = L::from_array(ctx, v);
            kinetic(&b, motion(v).forward, L::from_array(ctx, f)).to_array()
        });
        (table, stop, start, clamped, moving)
    }

    /// Every `(v, x)` pair of two lists, in chunks of eight lanes (the last one padded).
    fn chunks(a: &[f64], b: &[f64]) -> Vec<([f64; N], [f64; N])> {
        let pairs: Vec<(f64, f64)> = a
            .iter()
            .flat_map(|&p| b.iter().map(move |&q| (p, q)))
            .collect();
        pairs
            .chunks(N)
            .map(|c| {
                let get = |l: usize| c.get(l).copied().unwrap_or(c[0]);
                (
                    std::array::from_fn(|l| get(l).0),
                    std::array::from_fn(|l| get(l).1),
                )
            })
            .collect()
    }

    fn check_lane_type(
        name: &str,
        (table, stop, start, clamped, moving): (Eval, Rule, Rule, Rule, Kinetic),
    ) {
        for band in bands() {
            for (v, f) in chunks(&VELOCITIES, &forces(&band)) {
                let got = table(&band, v, f);
                let kinetic_a = moving(&band, v, f);
                for l in 0..N {
                    let scalar = friction(&band, &motion(v[l]), f[l]);
                    let documented = documented_table(&band, v[l], f[l]);
                    let (a, fw, bw) = got[l];
                    assert_eq!((fw, bw), documented, "{name}: v = {}, f = {:e}", v[l], f[l]);
                    assert_eq!((scalar.forward, scalar.backward), documented);
                    let expected = match documented {
                        (true, _) => f[l] + band.neg_forward_kinetic,
                        (_, true) => f[l] + band.backward_kinetic,
                        _ => 0.0,
                    };
                    assert_eq!(
                        a.to_bits(),
                        expected.to_bits(),
                        "{name}: v = {}, f = {:e}",
                        v[l],
                        f[l]
                    );
                    assert_eq!(scalar.a.to_bits(), expected.to_bits());
                    if v[l] != 0.0 {
                        // A moving node: `kinetic` is the table's acceleration, to the bit.
                        assert_eq!(
                            kinetic_a[l].to_bits(),
                            expected.to_bits(),
                            "{name}: kinetic, v = {}, f = {:e}",
                            v[l],
                            f[l]
                        );
                        let k = kinetic(&band, v[l] > 0.0, f[l]);
                        assert_eq!(k.to_bits(), expected.to_bits());
                    }
                }
            }
        }
        for (v, raw) in chunks(&VELOCITIES, &raws()) {
            let got = stop(v, raw);
            for l in 0..N {
                // docs/model.md §4: a sliding node whose velocity would be zero or reversed.
                let documented = v[l] != 0.0 && (raw[l] == 0.0 || (raw[l] > 0.0) != (v[l] > 0.0));
                assert_eq!(
                    got[l], documented,
                    "{name}: v = {}, raw = {:e}",
                    v[l], raw[l]
                );
                assert_eq!(stops(true, &motion(v[l]), raw[l]), documented);
            }
            let got = start(v, raw);
            for l in 0..N {
                // docs/model.md §5: a node at rest whose new velocity is not zero.
                let documented = v[l] == 0.0 && raw[l] != 0.0;
                assert_eq!(
                    got[l], documented,
                    "{name}: v = {}, new = {:e}",
                    v[l], raw[l]
                );
                assert_eq!(starts(&motion(v[l]), raw[l]), documented);
            }
        }
        let limits = [0.1, 0.0, f64::INFINITY];
        let commands: Vec<f64> = limits
            .iter()
            .flat_map(|&d| around(d))
            .chain(around(0.0))
            .chain(around(-0.0))
            .chain([f64::NAN, -3.0, 3.0])
            .collect();
        for (raw, limit) in chunks(&commands, &limits) {
            let same = clamped(raw, limit);
            for l in 0..N {
                assert!(same[l], "{name}: clamp({:e}, {})", raw[l], limit[l]);
                // Eq. 7 as documented: 0 below 0, d above d, the command between; NaN stays.
                let u = clamp(raw[l], limit[l]);
                if raw[l].is_nan() {
                    assert!(u.is_nan());
                } else if raw[l] < 0.0 {
                    assert_eq!(u.to_bits(), 0.0f64.to_bits());
                } else if raw[l] > limit[l] {
                    assert_eq!(u, limit[l]);
                } else {
                    assert_eq!(u.to_bits(), raw[l].to_bits());
                }
            }
        }
    }

    #[test]
    fn every_lane_type_follows_the_documented_laws_at_the_edges() {
        let mut exercised = vec!["f64", "F8"];
        check_lane_type("F8", eight::<F8>(()));
        #[cfg(target_arch = "x86_64")]
        match crate::simd::zmm::Z8::available() {
            Some(ctx) => {
                check_lane_type("Z8", eight::<crate::simd::zmm::Z8>(ctx));
                exercised.push("Z8 (AVX-512)");
            }
            None => eprintln!("AVX-512 is not available on this CPU: the Z8 lane type was skipped"),
        }
        #[cfg(target_arch = "x86_64")]
        match crate::simd::ymm::Y8::available() {
            Some(ctx) => {
                check_lane_type("Y8", eight::<crate::simd::ymm::Y8>(ctx));
                exercised.push("Y8 (AVX2)");
            }
            None => eprintln!("AVX2 is not available on this CPU: the Y8 lane type was skipped"),
        }
        #[cfg(target_arch = "x86_64")]
        {
            use crate::integrators::compact::OneRegister;
            match OneRegister::available() {
                Some(ctx) => {
                    check_lane_type("compact registers", eight::<OneRegister>(ctx));
                    exercised.push("compact registers (AVX-512)");
                }
                None => eprintln!(
                    "AVX-512 is not available on this CPU: the compact path's registers were skipped"
                ),
            }
            use crate::integrators::compact::TwoRegisters;
            match TwoRegisters::available() {
                Some(ctx) => {
                    check_lane_type("compact registers", eight::<TwoRegisters>(ctx));
                    exercised.push("compact registers (AVX2)");
                }
                None => eprintln!(
                    "AVX2 is not available on this CPU: the compact path's AVX2 registers were skipped"
                ),
            }
        }
        eprintln!(
            "lane types checked against the laws: {}",
            exercised.join(", ")
        );
    }
}
