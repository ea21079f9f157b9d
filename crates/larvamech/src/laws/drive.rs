//! The sinusoidal drive `F cos(ωt + φ)` of docs/model.md §2, at every step of a fixed-step run.
//!
//! Evaluating `cos` at every step costs more than the rest of a step of the paper's body (one
//! libm call is ~10 ns; it cannot be vectorised bit for bit, and inside the AVX-512 loops it
//! spills every register). So a run turns the drive's phasor `(F cos θ, F sin θ)` by the step's
//! angle `ωh` at each step ([`turn`]: four multiplies and two adds, in any lane type), and
//! re-anchors it on the exact value ([`Phasor::anchor`]) every [`ANCHOR_EVERY`] steps, counted
//! from the run's start. Step `n`'s value is thus a function of `n` alone ([`Phasor::at`]), the
//! same whichever path runs the body, however a run is cut into pieces, and for every lane of a
//! batch whatever its neighbours do.
//!
//! **Error.** Each turn rounds four products and two sums (relative error a few units of
//! 2⁻⁵³), and the turn's `(cos ωh, sin ωh)` are themselves rounded, so after `r` turns the
//! phasor is off by at most about `3 r ε F`: with `r < 256`, below `1e-13 F`. The anchor is
//! the exact value at the step's time `t = t₀ + n h` ([`Phasor::at_step`]): `cos` of `ωt + φ`
//! with the roundings of `n h`, of `t₀ + n h`, of `ωt` and of `+ φ` carried as a correction
//! (each found exactly by an `fma` or a two-sum), so that a long run (`ωt` of 10⁶ and more,
//! where the rounded argument alone would be off by 10⁻¹⁰) stays as exact as its start.
//! `tests` checks both: the turned phasor against the anchor evaluated at every step, over
//! long runs and fast drives, to `1e-12 F`.

use crate::simd::Lane;

/// Steps between two anchors (docs/model.md §4): the turned value stays within about `1e-13 F`.
pub(crate) const ANCHOR_EVERY: u64 = 256;

/// A drive at one step: `F cos θ` (its force) and `F sin θ` (what turns it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Phasor<L> {
    /// `F cos θ`: the force.
    pub cos: L,
    /// `F sin θ`.
    pub sin: L,
}

/// The turn of one step: `(cos ωh, sin ωh)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Turn<L> {
    pub cos: L,
    pub sin: L,
}

/// The drive of `F`, `ω`, `φ` (validated, finite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Wave {
    pub amplitude: f64,
    pub omega: f64,
    pub phase: f64,
}

impl From<&crate::Drive> for Wave {
    fn from(d: &crate::Drive) -> Wave {
        Wave {
            amplitude: d.amplitude,
            omega: d.omega,
            phase: d.phase,
        }
    }
}

impl Wave {
    /// A drive of zero amplitude (an empty batch lane).
    pub const ZERO: Wave = Wave {
        amplitude: 0.0,
        omega: 0.0,
        phase: 0.0,
    };

    /// The turn of one step `h`.
    pub fn turn(&self, h: f64) -> Turn<f64> {
        let (sin, cos) = (self.omega * h).sin_cos();
        Turn { cos, sin }
    }
}

/// `a + b` as the rounded sum and its rounding error, exactly (Knuth's two-sum).
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

impl Phasor<f64> {
    /// The exact phasor at time `t + t_lo` (`t_lo` a correction below an ulp of `t`):
    /// `F cos(ω(t + t_lo) + φ)` and `F sin(…)`, the argument formed as `hi + lo`, `lo` the
    /// rounding errors of `ωt` and of the sum plus `ω t_lo` (first order in `lo`, which is
    /// below an ulp of `hi`).
    fn exact(w: &Wave, t: f64, t_lo: f64) -> Self {
        let p = w.omega * t;
        let p_err = w.omega.mul_add(t, -p);
        let (hi, sum_err) = two_sum(p, w.phase);
        let lo = p_err + sum_err + w.omega * t_lo;
        let (s, c) = hi.sin_cos();
        Phasor {
            cos: w.amplitude * (c - lo * s),
            sin: w.amplitude * (s + lo * c),
        }
    }

    /// The exact phasor at time `t` ([`Drive::force`](crate::Drive::force)).
    pub fn anchor(w: &Wave, t: f64) -> Self {
        Phasor::exact(w, t, 0.0)
    }

    /// The exact phasor at step `n` of a run from `origin` with step `h`: at the time
    /// `origin + n h` of real numbers, whose rounding is carried into the argument.
    pub fn at_step(w: &Wave, origin: f64, h: f64, n: f64) -> Self {
        let p = n * h;
        let p_err = n.mul_add(h, -p);
        let (t, t_err) = two_sum(origin, p);
        Phasor::exact(w, t, t_err + p_err)
    }

    /// The phasor at step `n` of a run that started at `origin` with step `h`: the anchor at
    /// the last multiple of [`ANCHOR_EVERY`] at or before `n`, turned to `n`. What
    /// [`Phasor::next`] gives step after step, in one call.
    pub fn at(w: &Wave, turn: &Turn<f64>, origin: f64, h: f64, n: u64) -> Self {
        let a = n - n % ANCHOR_EVERY;
        let mut p = Phasor::at_step(w, origin, h, a as f64);
        for _ in a..n {
            p = self::turn(p, *turn);
        }
        p
    }

    /// The phasor at step `n + 1`, from `self` at step `n`.
    #[inline(always)]
    pub fn next(self, w: &Wave, turn: &Turn<f64>, origin: f64, h: f64, n: u64) -> Self {
        if (n + 1).is_multiple_of(ANCHOR_EVERY) {
            Phasor::at_step(w, origin, h, (n + 1) as f64)
        } else {
            self::turn(self, *turn)
        }
    }
}

/// The phasor one step on: turned by `ωh`.
#[inline(always)]
pub(crate) fn turn<L: Lane>(p: Phasor<L>, r: Turn<L>) -> Phasor<L> {
    Phasor {
        cos: p.cos * r.cos - p.sin * r.sin,
        sin: p.sin * r.cos + p.cos * r.sin,
    }
}

/// The drives of one body at one step: each drive's phasor, kept in step with a run's step
/// count (the fixed step on one body, the compact path).
#[derive(Debug, Clone)]
pub(crate) struct Clock {
    waves: Vec<Wave>,
    turns: Vec<Turn<f64>>,
    origin: f64,
    h: f64,
    /// The step the phasors are at.
    n: u64,
    phasors: Vec<Phasor<f64>>,
}

impl Clock {
    /// The drives of `model` in a run from `origin` with step `h`, at step 0.
    pub fn new(model: &crate::Model, origin: f64, h: f64) -> Clock {
        let waves: Vec<Wave> = model.drives().iter().map(Wave::from).collect();
        let turns = waves.iter().map(|w| w.turn(h)).collect();
        let phasors = waves
            .iter()
            .map(|w| Phasor::at_step(w, origin, h, 0.0))
            .collect();
        Clock {
            waves,
            turns,
            origin,
            h,
            n: 0,
            phasors,
        }
    }

    /// The phasors at step `n` (turned there from where they are when `n` is the next step,
    /// evaluated afresh otherwise).
    pub fn at(&mut self, n: u64) -> &[Phasor<f64>] {
        if n == self.n + 1 {
            self.step();
        } else if n != self.n {
            for ((p, w), r) in self.phasors.iter_mut().zip(&self.waves).zip(&self.turns) {
                *p = Phasor::at(w, r, self.origin, self.h, n);
            }
            self.n = n;
        }
        &self.phasors
    }

    /// One step on.
    #[inline(always)]
    pub fn step(&mut self) {
        let n = self.n;
        for ((p, w), r) in self.phasors.iter_mut().zip(&self.waves).zip(&self.turns) {
            *p = p.next(w, r, self.origin, self.h, n);
        }
        self.n = n + 1;
    }

    /// Whether the next step is an anchor's ([`Clock::step`] evaluates the phasors afresh
    /// there, a libm call; [`Clock::turn`] does the other steps).
    #[inline(always)]
    pub fn anchor_next(&self) -> bool {
        (self.n + 1).is_multiple_of(ANCHOR_EVERY)
    }

    /// One step on where that is not an anchor's ([`Clock::anchor_next`]): [`Clock::step`]
    /// without its call, for a loop that keeps its registers over the steps between anchors.
    #[inline(always)]
    pub fn turn(&mut self) {
        debug_assert!(!self.anchor_next(), "a turn onto an anchor");
        for (p, r) in self.phasors.iter_mut().zip(&self.turns) {
            *p = self::turn(*p, *r);
        }
        self.n += 1;
    }

    /// The phasors where they are.
    pub fn phasors(&self) -> &[Phasor<f64>] {
        &self.phasors
    }

    /// The clock of a body with one drive, at step `n`, by value: a loop that keeps it in
    /// registers instead of the clock's vectors (the compact path), and gives it back with
    /// [`Clock::set_one`].
    pub fn one(&mut self, n: u64) -> One {
        assert_eq!(self.waves.len(), 1, "a clock of one drive");
        self.at(n);
        One {
            wave: self.waves[0],
            turn: self.turns[0],
            origin: self.origin,
            h: self.h,
            n,
            phasor: self.phasors[0],
        }
    }

    /// The clock at the step `one` (from [`Clock::one`]) got to.
    pub fn set_one(&mut self, one: &One) {
        self.phasors[0] = one.phasor;
        self.n = one.n;
    }
}

/// One drive's [`Clock`] by value ([`Clock::one`]): the same phasor at every step, turned by
/// the same [`Phasor::next`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct One {
    wave: Wave,
    turn: Turn<f64>,
    origin: f64,
    h: f64,
    /// The step the phasor is at.
    n: u64,
    pub phasor: Phasor<f64>,
}

impl One {
    /// A drive of zero amplitude at step 0, for a loop compiled without drives or with the
    /// whole clock.
    pub const IDLE: One = One {
        wave: Wave::ZERO,
        turn: Turn { cos: 1.0, sin: 0.0 },
        origin: 0.0,
        h: 0.0,
        n: 0,
        phasor: Phasor { cos: 0.0, sin: 0.0 },
    };

    /// One step on ([`Clock::step`]), with `turn` doing [`turn`]'s operations (a vectorised
    /// loop's own instructions for them).
    #[inline(always)]
    pub fn step_by(&mut self, turn: impl FnOnce(Phasor<f64>, Turn<f64>) -> Phasor<f64>) {
        let n = self.n;
        self.phasor = if (n + 1).is_multiple_of(ANCHOR_EVERY) {
            Phasor::at_step(&self.wave, self.origin, self.h, (n + 1) as f64)
        } else {
            turn(self.phasor, self.turn)
        };
        self.n = n + 1;
    }

    /// Whether the next step is an anchor's ([`One::step_by`] evaluates the phasor afresh
    /// there, a libm call; [`One::turn_by`] does the other steps).
    #[inline(always)]
    pub fn anchor_next(&self) -> bool {
        (self.n + 1).is_multiple_of(ANCHOR_EVERY)
    }

    /// One step on where that is not an anchor's ([`One::anchor_next`]): [`One::step_by`]
    /// without its call, for a loop that keeps its registers over the steps between anchors
    /// (a call clobbers every vector register).
    #[inline(always)]
    pub fn turn_by(&mut self, turn: impl FnOnce(Phasor<f64>, Turn<f64>) -> Phasor<f64>) {
        debug_assert!(!self.anchor_next(), "a turn onto an anchor");
        self.phasor = turn(self.phasor, self.turn);
        self.n += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs of `steps` steps: the turned phasor against the anchor evaluated at every step.
    fn worst_error(w: Wave, origin: f64, h: f64, steps: u64) -> f64 {
        let turn = w.turn(h);
        let mut p = Phasor::at_step(&w, origin, h, 0.0);
        let mut worst: f64 = 0.0;
        for n in 0..steps {
            let exact = Phasor::at_step(&w, origin, h, n as f64);
            worst = worst.max((p.cos - exact.cos).abs() / w.amplitude);
            p = p.next(&w, &turn, origin, h, n);
        }
        worst
    }

    #[test]
    fn the_turned_drive_stays_within_1e_12_of_the_exact_one() {
        for (omega, h, origin, steps) in [
            (1.0, 1e-3, 0.0, 100_000),
            (2.2, 5e-3, 0.0, 100_000),
            (0.05, 5e-3, 0.0, 10_000),
            (37.0, 1e-3, 0.0, 100_000),
            // A fast drive: a quarter turn per step.
            (1570.0, 1e-3, 0.0, 20_000),
            // Late in a long run: ωt near 10⁷, where the rounding of ωt alone would be 1e-9.
            (3.0, 1e-3, 3.3e6, 20_000),
            (0.7, 0.02, -1.2e5, 20_000),
        ] {
            for phase in [0.0, 1.0, -2.5] {
                let w = Wave {
                    amplitude: 0.37,
                    omega,
                    phase,
                };
                let e = worst_error(w, origin, h, steps);
                assert!(e < 1e-12, "ω = {omega}, h = {h}, t0 = {origin}: {e:e}");
            }
        }
    }

    #[test]
    fn the_anchor_is_the_plain_formula_where_that_is_exact() {
        // Small arguments: ωt is exact or nearly, so cos(ωt + φ) as written is the value.
        for (omega, t, phase) in [(1.0, 0.5, 0.0), (2.0, 0.25, 0.0), (0.0, 3.0, 1.2)] {
            let w = Wave {
                amplitude: 1.5,
                omega,
                phase,
            };
            let a = Phasor::anchor(&w, t);
            assert_eq!(a.cos, 1.5 * (omega * t + phase).cos());
            assert_eq!(a.sin, 1.5 * (omega * t + phase).sin());
            // A step whose time is exact: the same value.
            assert_eq!(Phasor::at_step(&w, 0.0, t / 4.0, 4.0), a);
        }
        // A long run: cos(ωt) with ωt = 2πk exactly in real numbers is 1. t = 2πk/ω cannot be
        // written exactly, so take ω = 1 and t = the double nearest 2πk, whose distance δ from
        // 2πk is known to the bit in double-double: cos(t) = cos(δ) ≈ 1 - δ²/2, sin(t) = δ.
        let k = 1_000_000.0;
        let (two_pi_hi, two_pi_lo) = (std::f64::consts::TAU, 2.4492935982947064e-16);
        let t = k * two_pi_hi;
        // t - 2πk = (k·2π_hi - t) exactly via fma, plus -k·2π_lo.
        let delta = -(k.mul_add(two_pi_hi, -t)) - k * two_pi_lo;
        let w = Wave {
            amplitude: 1.0,
            omega: 1.0,
            phase: 0.0,
        };
        let a = Phasor::anchor(&w, t);
        assert!((a.sin - delta).abs() < 1e-15, "{} vs {delta}", a.sin);
        assert!((a.cos - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_phasor_at_any_step_is_the_one_stepped_there() {
        let w = Wave {
            amplitude: 0.4,
            omega: 1.3,
            phase: 0.2,
        };
        let (origin, h) = (2.5, 1e-3);
        let turn = w.turn(h);
        let mut p = Phasor::at_step(&w, origin, h, 0.0);
        for n in 0..3 * ANCHOR_EVERY + 7 {
            assert_eq!(p, Phasor::at(&w, &turn, origin, h, n), "step {n}");
            p = p.next(&w, &turn, origin, h, n);
        }
    }
}
