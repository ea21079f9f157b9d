//! Every choice the paper leaves open, as a named parameter with a documented default and a
//! documented allowed range, declared together (docs/model.md §6, "Unstated amounts").
//!
//! A value is checked twice over, before any work starts: [`ReproduceParams::set`] against the
//! parameter's own range, [`ReproduceParams::validate`] against the others (a grid's ends, the
//! steps a duration implies, the runs a grid implies). The limits on size are those of the
//! command line's `run` and `sweep`: at most 10¹² steps per run (the library's), at most 4 GiB
//! of recorded trajectory, at most 10⁷ runs in one figure.

use crate::readings::{GainChoice, LedgerNorm, NumList};
use larvamech::{Field, ParamError, Scheme, Topology};
use std::fmt;

/// Most fixed steps one run may take (the library's limit, `RunSettings::validate`).
pub const MAX_STEPS: f64 = 1e12;
/// Most bytes of trajectory a figure may hold in memory (the limit of `larvamech run`).
pub const MAX_RECORDING_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;
/// Most runs one figure's grid may ask for (the limit of `larvamech sweep`).
pub const MAX_RUNS: f64 = 1e7;

/// What values a parameter allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Allowed {
    /// A number between `lo` and `hi`, each end included or not; an infinite end that is
    /// included means infinity itself is allowed (e.g. `d = inf`, no saturation). NaN never is.
    Number {
        /// Lower end.
        lo: f64,
        /// Whether `lo` itself is allowed.
        lo_included: bool,
        /// Upper end.
        hi: f64,
        /// Whether `hi` itself is allowed.
        hi_included: bool,
    },
    /// A whole number in `[lo, hi]`.
    Count {
        /// Smallest.
        lo: usize,
        /// Largest.
        hi: usize,
    },
    /// One of the integration schemes.
    Scheme,
    /// One of the named values given (the parse checks it; this is what the error says).
    Choice(&'static str),
    /// A comma-separated list whose every value lies in `[lo, hi]` (an infinite `hi` allowed
    /// only when `infinite` is true).
    Each {
        /// Smallest.
        lo: f64,
        /// Largest.
        hi: f64,
        /// Whether infinity itself is allowed.
        infinite: bool,
    },
}

/// A list whose every value lies in `[lo, hi]`, infinity allowed if `hi` is.
const fn each(lo: f64, hi: f64) -> Allowed {
    Allowed::Each {
        lo,
        hi,
        infinite: true,
    }
}

/// A list whose every value is finite and lies in `(lo, hi]`.
const fn each_finite(lo: f64, hi: f64) -> Allowed {
    Allowed::Each {
        lo,
        hi,
        infinite: false,
    }
}

/// `(lo, hi]`.
const fn above(lo: f64, hi: f64) -> Allowed {
    Allowed::Number {
        lo,
        lo_included: false,
        hi,
        hi_included: true,
    }
}

/// `[lo, hi]`.
const fn within(lo: f64, hi: f64) -> Allowed {
    Allowed::Number {
        lo,
        lo_included: true,
        hi,
        hi_included: true,
    }
}

/// `[lo, inf]`, infinity included.
const fn at_least(lo: f64) -> Allowed {
    within(lo, f64::INFINITY)
}

/// `[lo, hi]` whole numbers.
const fn count(lo: usize, hi: usize) -> Allowed {
    Allowed::Count { lo, hi }
}

impl Allowed {
    /// Whether `v` (the parameter's value as a number; `None` for a scheme) is allowed.
    fn admits(&self, v: Option<f64>) -> bool {
        match (*self, v) {
            (Allowed::Scheme | Allowed::Choice(_), _) => true,
            (Allowed::Each { .. }, _) => true,
            (_, None) => false,
            (
                Allowed::Number {
                    lo,
                    lo_included,
                    hi,
                    hi_included,
                },
                Some(v),
            ) => {
                let above_lo = if lo_included { v >= lo } else { v > lo };
                let below_hi = if hi_included { v <= hi } else { v < hi };
                !v.is_nan() && above_lo && below_hi
            }
            (Allowed::Count { lo, hi }, Some(v)) => v >= lo as f64 && v <= hi as f64,
        }
    }
}

impl fmt::Display for Allowed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Allowed::Number {
                lo,
                lo_included,
                hi,
                hi_included,
            } => write!(
                f,
                "a number in {}{lo}, {hi}{}",
                if lo_included { "[" } else { "(" },
                if hi_included { "]" } else { ")" }
            ),
            Allowed::Count { lo, hi } => write!(f, "a whole number in [{lo}, {hi}]"),
            Allowed::Scheme => f.write_str("one of euler, symplectic, exact"),
            Allowed::Choice(what) => f.write_str(what),
            Allowed::Each { lo, hi, infinite } => write!(
                f,
                "a comma-separated list of numbers in {}{lo}, {hi}]",
                if infinite { "[" } else { "(" }
            ),
        }
    }
}

/// A parameter's value as a number, for its range check.
trait AsNumber {
    fn as_number(&self) -> Option<f64>;

    /// Whether `allowed` admits this value (a list: every one of its values).
    fn admitted_by(&self, allowed: &Allowed) -> bool {
        allowed.admits(self.as_number())
    }
}

impl AsNumber for NumList {
    fn as_number(&self) -> Option<f64> {
        None
    }

    fn admitted_by(&self, allowed: &Allowed) -> bool {
        match *allowed {
            Allowed::Each { lo, hi, infinite } => self.0.iter().all(|&v| {
                !v.is_nan()
                    && (if infinite { v >= lo } else { v > lo })
                    && v <= hi
                    && (infinite || v.is_finite())
            }),
            _ => false,
        }
    }
}

impl AsNumber for Topology {
    fn as_number(&self) -> Option<f64> {
        None
    }
}

impl AsNumber for GainChoice {
    fn as_number(&self) -> Option<f64> {
        None
    }
}

impl AsNumber for LedgerNorm {
    fn as_number(&self) -> Option<f64> {
        None
    }
}

impl AsNumber for f64 {
    fn as_number(&self) -> Option<f64> {
        Some(*self)
    }
}

impl AsNumber for usize {
    fn as_number(&self) -> Option<f64> {
        Some(*self as f64)
    }
}

impl AsNumber for Scheme {
    fn as_number(&self) -> Option<f64> {
        None
    }
}

macro_rules! reproduce_params {
    ($( $(#[doc = $doc:literal])* $name:ident : $ty:ty = $default:expr, in $allowed:expr ),* $(,)?) => {
        /// The open choices of the reproduction. Each can be overridden by name
        /// ([`ReproduceParams::set`]); [`ReproduceParams::entries`] lists them for the report,
        /// [`ReproduceParams::allowed`] gives each one's range.
        #[derive(Debug, Clone, PartialEq)]
        pub struct ReproduceParams {
            $( $(#[doc = $doc])* pub $name: $ty, )*
        }

        impl Default for ReproduceParams {
            fn default() -> Self {
                ReproduceParams { $( $name: $default, )* }
            }
        }

        impl ReproduceParams {
            /// Every parameter as `(name, value, description)`.
            pub fn entries(&self) -> Vec<(&'static str, String, &'static str)> {
                vec![ $( (stringify!($name), self.$name.to_string(), concat!($($doc),*).trim()), )* ]
            }

            /// The values parameter `name` allows, or `None` for an unknown name.
            pub fn allowed(name: &str) -> Option<Allowed> {
                match name {
                    $( stringify!($name) => Some($allowed), )*
                    _ => None,
                }
            }

            /// Every parameter's name, in declaration order.
            pub fn names() -> &'static [&'static str] {
                &[$(stringify!($name)),*]
            }

            /// Sets the parameter `name` from its text form, checked against its own range
            /// ([`ReproduceParams::allowed`]); [`ReproduceParams::validate`] checks the
            /// parameters against each other once all are set.
            pub fn set(&mut self, name: &str, value: &str) -> Result<(), ParamError> {
                match name {
                    $( stringify!($name) => {
                        let allowed: Allowed = $allowed;
                        let refuse = || ParamError::new(Field::Other(stringify!($name)), value.trim(), format!("must be {allowed}"));
                        let v = value.trim().parse::<$ty>().map_err(|_| refuse())?;
                        if !v.admitted_by(&allowed) {
                            return Err(refuse());
                        }
                        self.$name = v;
                        Ok(())
                    } )*
                    _ => Err(ParamError::new(
                        Field::Other("parameter"),
                        name,
                        format!("unknown parameter; known: {}", Self::names().join(", ")),
                    )),
                }
            }

            /// Checks every value against its own range.
            fn check_ranges(&self) -> Result<(), ParamError> {
                $(
                    let allowed: Allowed = $allowed;
                    if !self.$name.admitted_by(&allowed) {
                        return Err(ParamError::new(
                            Field::Other(stringify!($name)),
                            &self.$name,
                            format!("must be {allowed}"),
                        ));
                    }
                )*
                Ok(())
            }
        }
    };
}

reproduce_params! {
    /// Integration scheme of every figure's runs: symplectic, euler (the paper's) or exact (the convergence study always runs all three).
    scheme: Scheme = Scheme::Symplectic, in Allowed::Scheme,
    /// Time step of every fixed-step run except the resonance sweeps (with scheme = exact, the sample interval is dt × the figure's stride).
    dt: f64 = 1e-3, in above(0.0, 0.1),
    /// Displacement of the free node at the start of Fig. 3 (released from ±this).
    fig3_start: f64 = 2.0, in above(0.0, 100.0),
    /// Duration of the Fig. 3 runs.
    fig3_t_end: f64 = 30.0, in above(0.0, 1e6),
    /// How far the head node is pushed back at the start of Figs. 4, 6 and 7 ("almost fully compressed").
    compression: f64 = 2.0, in above(0.0, 100.0),
    /// Duration of the Fig. 4A/4B and Fig. 6 runs.
    fig4_t_end: f64 = 60.0, in above(0.0, 1e6),
    /// Step of the damping grid of Fig. 4C (from 0 to fig4c_zeta_max).
    fig4c_zeta_step: f64 = 0.05, in above(0.0, 100.0),
    /// Largest damping ratio of Fig. 4C.
    fig4c_zeta_max: f64 = 2.0, in within(0.0, 100.0),
    /// Longest a Fig. 4C wave may run before its movements are counted (overdamped waves never stop exactly).
    fig4c_t_max: f64 = 100.0, in above(0.0, 1e6),
    /// Lowest drive frequency of Fig. 5.
    fig5_omega_min: f64 = 0.05, in above(0.0, 100.0),
    /// Highest drive frequency of Fig. 5.
    fig5_omega_max: f64 = 2.2, in above(0.0, 100.0),
    /// Number of drive frequencies of Fig. 5.
    fig5_points: usize = 120, in count(2, 1_000_000),
    /// Drive cycles averaged over at each frequency (the paper: 100).
    fig5_cycles: f64 = 100.0, in above(0.0, 1e6),
    /// Time step of the resonance sweeps.
    fig5_dt: f64 = 5e-3, in above(0.0, 0.1),
    /// Drive amplitude F on the tail.
    fig5_amplitude: f64 = 1.0, in above(0.0, 1e6),
    /// Forward/backward friction ratio of Fig. 5B (with gamma = 0.9, gamma_ks = 0.1).
    fig5b_gamma_fb: f64 = 0.4, in above(0.0, 100.0),
    /// Feedback gain of Fig. 6.
    fig6_beta: f64 = 0.105, in within(0.0, 100.0),
    /// Muscle limit d of Fig. 6 (the paper does not state it; inf = no saturation).
    fig6_d: f64 = 0.1, in at_least(0.0),
    /// The gain Fig. 6's claim is judged at: literal (fig6_beta, the paper's 0.105) or tuned (the Fig. 7A root of the same reading, at d = fig6_d).
    fig6_gain: GainChoice = GainChoice::Literal, in Allowed::Choice("literal or tuned"),
    /// Window over which Fig. 7 measures the change in total energy.
    fig7_window: f64 = 40.0, in above(0.0, 1e6),
    /// Largest gain of the Fig. 7 sweeps.
    fig7_beta_max: f64 = 0.4, in above(0.0, 100.0),
    /// Number of gains on the Fig. 7A grid.
    fig7_points: usize = 41, in count(2, 1_000_000),
    /// Saturating muscle limit of Fig. 7A.
    fig7_d: f64 = 0.1, in at_least(0.0),
    /// Muscle limit d of Fig. 7B (inf = no saturation).
    fig7b_d: f64 = f64::INFINITY, in at_least(0.0),
    /// Continuous locomotion (Figs. 6, 7B): in the last fig7_tail_fraction of the window every node slides and the centre of mass advances.
    fig7_tail_fraction: f64 = 0.25, in above(0.0, 1.0),
    /// Head–tail link of the whole-body figures (4A, 4B, 4C, 5A, 5B, 6, 7A, 7B): rigid (the text's constraint), ring (a spring-damper link with a muscle), ring-passive-link (without the muscle) or open.
    link: Topology = Topology::Rigid, in Allowed::Choice("one of rigid, ring, ring-passive-link, open"),
    /// Forward/backward friction ratio of Figs. 4A, 4B, 6 and 7A ("parameters as in Fig. 4A": the caption says 0.9, the text 0.4).
    gamma_fb: f64 = 0.4, in above(0.0, 100.0),
    /// How the ledger error of the convergence study is normalised: e0+work (by K0 + U0 + |muscle work| + |drive work|) or e0 (by K0 + U0 alone).
    ledger_norm: LedgerNorm = LedgerNorm::E0PlusWork, in Allowed::Choice("e0+work or e0"),
    /// Step of the gain grid on which Figs. 6, 7A and 7C look for the first upward sign change of ΔE.
    fig7_root_step: f64 = 0.01, in above(0.0, 100.0),
    /// Largest gain of that grid.
    fig7_root_max: f64 = 0.3, in above(0.0, 100.0),
    /// The root of ΔE(β) is bisected until its bracket is at most this wide.
    fig7_root_tol: f64 = 1e-4, in above(0.0, 1.0),
    /// Muscle limits d of Fig. 7C (inf = no saturation).
    fig7c_d: NumList = NumList(vec![f64::INFINITY, 0.1]), in each(0.0, f64::INFINITY),
    /// Forward/backward friction ratios of Fig. 7C.
    fig7c_gamma_fb: NumList = NumList(vec![0.9, 0.4]), in each_finite(0.0, 10.0),
    /// Start compressions of Fig. 7C.
    fig7c_compressions: NumList = NumList(vec![0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0]), in each_finite(0.0, 10.0),
    /// Windows of Fig. 7C.
    fig7c_windows: NumList = NumList(vec![40.0, 100.0]), in each_finite(0.0, 1e4),
    /// Step of the gain grid of Fig. 6B.
    fig6b_beta_step: f64 = 0.005, in above(0.0, 100.0),
    /// Largest gain of Fig. 6B.
    fig6b_beta_max: f64 = 0.3, in above(0.0, 100.0),
    /// Start compressions of Fig. 6B.
    fig6b_compressions: NumList = NumList(vec![0.9, 1.2, 1.35, 2.0, 2.5]), in each_finite(0.0, 10.0),
    /// Duration of the Fig. 6B runs (sustained = over the last fig7_tail_fraction of it).
    fig6b_t_end: f64 = 200.0, in above(0.0, 1e6),
    /// Sample interval at which Fig. 6B looks for sliding nodes.
    fig6b_sample: f64 = 0.01, in above(0.0, 1e3),
    /// Fig. 6B: the centre of mass must advance more than this over the last part.
    fig6b_min_advance: f64 = 0.5, in within(0.0, 1e6),
    /// Drive amplitudes F of Fig. 5C.
    fig5c_amplitudes: NumList = NumList(vec![1.0, 2.0, 5.0, 10.0, 30.0]), in each_finite(0.0, 1e3),
    /// Frequencies of Fig. 5C (over ω₁ ± 20 %).
    fig5c_points: usize = 81, in count(5, 1_000_000),
    /// Secant steps of Fig. 5C's search for the equivalent damping ratio.
    fig5c_secant_steps: usize = 6, in count(0, 1_000),
    /// Largest time step of the convergence study (steps run 1, 2, 5 per decade down to convergence_dt_min).
    convergence_dt_max: f64 = 1e-1, in above(0.0, 1.0),
    /// Smallest time step of the convergence study.
    convergence_dt_min: f64 = 1e-5, in above(0.0, 1.0),
    /// Observed orders are fitted over the steps at most this large (the asymptotic range).
    convergence_fit_dt_max: f64 = 2e-4, in above(0.0, 1.0),
    /// Duration of the convergence study's runs (its errors are of the state at this time).
    convergence_t_end: f64 = 40.0, in above(0.0, 1e6),
}

/// Floats per recorded sample of an 11-node, 11-segment body (`t`, `x`, `v`, `u`).
const SAMPLE_FLOATS: f64 = 1.0 + 11.0 + 11.0 + 11.0;
/// Trajectories one figure records at once (Fig. 4A's four runs).
const RECORDED_AT_ONCE: f64 = 4.0;
/// Every recorded run samples every this many steps.
const RECORD_STRIDE: f64 = 10.0;

impl ReproduceParams {
    /// Checks every value against its range, then the parameters against each other, so that
    /// nothing a figure builds from them can fail or run away. A conflict between two parameters
    /// is blamed on the one that differs from its default (the one the caller set).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.check_ranges()?;
        let d = Self::default();
        // `a` must not exceed `b`.
        let ordered = |a: (&'static str, f64, f64), b: (&'static str, f64, f64), strict: bool| {
            let bad = if strict { a.1 >= b.1 } else { a.1 > b.1 };
            if !bad {
                return Ok(());
            }
            let relation = if strict { "exceed" } else { "be at least" };
            // Blame the upper end only when it alone was changed.
            if b.1 != b.2 && a.1 == a.2 {
                Err(ParamError::new(
                    Field::Other(b.0),
                    shown(b.1),
                    format!("must {relation} {} = {}", a.0, shown(a.1)),
                ))
            } else {
                let relation = if strict { "be below" } else { "not exceed" };
                Err(ParamError::new(
                    Field::Other(a.0),
                    shown(a.1),
                    format!("must {relation} {} = {}", b.0, shown(b.1)),
                ))
            }
        };
        // A gain grid's step against its largest gain.
        for (step, max) in [
            (
                ("fig7_root_step", self.fig7_root_step, d.fig7_root_step),
                ("fig7_root_max", self.fig7_root_max, d.fig7_root_max),
            ),
            (
                ("fig6b_beta_step", self.fig6b_beta_step, d.fig6b_beta_step),
                ("fig6b_beta_max", self.fig6b_beta_max, d.fig6b_beta_max),
            ),
        ] {
            ordered(step, max, false)?;
            if max.1 / step.1 > 10_000.0 {
                return Err(ParamError::new(
                    Field::Other(step.0),
                    shown(step.1),
                    format!("{} / {} must give at most 10000 grid points", max.0, step.0),
                ));
            }
        }
        ordered(
            ("dt", self.dt, d.dt),
            ("fig6b_sample", self.fig6b_sample, d.fig6b_sample),
            false,
        )?;
        ordered(
            ("fig5_omega_min", self.fig5_omega_min, d.fig5_omega_min),
            ("fig5_omega_max", self.fig5_omega_max, d.fig5_omega_max),
            true,
        )?;
        ordered(
            (
                "convergence_dt_min",
                self.convergence_dt_min,
                d.convergence_dt_min,
            ),
            (
                "convergence_dt_max",
                self.convergence_dt_max,
                d.convergence_dt_max,
            ),
            false,
        )?;
        ordered(
            (
                "convergence_dt_max",
                self.convergence_dt_max,
                d.convergence_dt_max,
            ),
            (
                "convergence_t_end",
                self.convergence_t_end,
                d.convergence_t_end,
            ),
            false,
        )?;
        // Steps per run: every run's duration over its step.
        let durations = [
            ("fig3_t_end", self.fig3_t_end, self.fig3_t_end, self.dt),
            ("fig4_t_end", self.fig4_t_end, self.fig4_t_end, self.dt),
            ("fig4c_t_max", self.fig4c_t_max, self.fig4c_t_max, self.dt),
            ("fig7_window", self.fig7_window, self.fig7_window, self.dt),
            ("fig6b_t_end", self.fig6b_t_end, self.fig6b_t_end, self.dt),
            (
                "fig7c_windows",
                longest(&self.fig7c_windows),
                longest(&self.fig7c_windows),
                self.dt,
            ),
            (
                "fig5_cycles",
                self.fig5_cycles,
                self.fig5_cycles * std::f64::consts::TAU / self.fig5_omega_min,
                self.fig5_dt,
            ),
        ];
        for (name, value, t, dt) in durations {
            let steps = t / dt;
            if steps > MAX_STEPS {
                return Err(ParamError::new(
                    Field::Other(name),
                    shown(value),
                    format!(
                        "the longest run would take {steps:.3e} steps of {}; at most {MAX_STEPS:e} are allowed",
                        shown(dt)
                    ),
                ));
            }
            if dt > t {
                return Err(ParamError::new(
                    Field::Other(name),
                    shown(value),
                    format!("a run would be shorter than one step of {}", shown(dt)),
                ));
            }
        }
        let steps = self.convergence_t_end / self.convergence_dt_min;
        if steps > 1e9 {
            return Err(ParamError::new(
                Field::Other("convergence_dt_min"),
                shown(self.convergence_dt_min),
                "convergence_t_end / convergence_dt_min must be at most 1e9 steps",
            ));
        }
        // Recorded trajectories (a sample every 10 steps of 11 nodes).
        for (name, t) in [
            ("fig3_t_end", self.fig3_t_end),
            ("fig4_t_end", self.fig4_t_end),
            ("fig7_window", self.fig7_window),
        ] {
            let bytes = t / self.dt / RECORD_STRIDE * SAMPLE_FLOATS * 8.0 * RECORDED_AT_ONCE;
            if bytes > MAX_RECORDING_BYTES {
                return Err(ParamError::new(
                    Field::Other(name),
                    shown(t),
                    format!(
                        "with dt = {} its runs would record about {:.1} GiB; at most 4 GiB are allowed: raise dt or shorten it",
                        shown(self.dt),
                        bytes / 1024f64.powi(3)
                    ),
                ));
            }
        }
        // Runs per figure grid.
        let zeta_points = (self.fig4c_zeta_max / self.fig4c_zeta_step).round() + 1.0;
        let grids = [
            (
                "fig4c_zeta_step",
                shown(self.fig4c_zeta_step),
                4.0 * zeta_points,
            ),
            (
                "fig5_points",
                self.fig5_points.to_string(),
                7.0 * self.fig5_points as f64,
            ),
            (
                "fig7_points",
                self.fig7_points.to_string(),
                20.0 * self.fig7_points as f64,
            ),
            (
                "fig6b_beta_step",
                shown(self.fig6b_beta_step),
                4.0 * len(&self.fig6b_compressions)
                    * ((self.fig6b_beta_max / self.fig6b_beta_step).floor() + 1.0),
            ),
            (
                "fig7c_compressions",
                self.fig7c_compressions.to_string(),
                4.0 * len(&self.fig7c_d)
                    * len(&self.fig7c_gamma_fb)
                    * len(&self.fig7c_compressions)
                    * len(&self.fig7c_windows)
                    * ((self.fig7_root_max / self.fig7_root_step).floor() + 1.0),
            ),
            (
                "fig5c_points",
                self.fig5c_points.to_string(),
                2.0 * len(&self.fig5c_amplitudes)
                    * self.fig5c_points as f64
                    * (2.0 + self.fig5c_secant_steps as f64),
            ),
        ];
        for (name, value, runs) in grids {
            if runs > MAX_RUNS {
                return Err(ParamError::new(
                    Field::Other(name),
                    value,
                    format!(
                        "the figure's grid would be {runs:.3e} runs; at most {MAX_RUNS:e} are allowed"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A much smaller version of every grid, for tests.
    pub fn reduced() -> Self {
        ReproduceParams {
            fig4c_zeta_step: 0.25,
            fig4c_t_max: 60.0,
            fig5_points: 40,
            fig5_cycles: 30.0,
            fig5_dt: 1e-2,
            fig7_points: 9,
            convergence_dt_min: 1e-4,
            convergence_fit_dt_max: 1e-3,
            convergence_t_end: 20.0,
            ..Self::default()
        }
    }
}

/// The largest value of a list.
fn longest(l: &NumList) -> f64 {
    l.0.iter().copied().fold(0.0, f64::max)
}

/// The number of values of a list.
fn len(l: &NumList) -> f64 {
    l.0.len() as f64
}

/// A value as it would be typed (`1e-5`, not `0.00001`).
fn shown(v: f64) -> String {
    format!("{v:?}")
}
