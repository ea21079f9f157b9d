//! Every choice the paper leaves open, as a named parameter with a documented default
//! (docs/model.md §6, "Unstated amounts").

use larvamech::{Field, ParamError, Scheme};

macro_rules! reproduce_params {
    ($( $(#[doc = $doc:literal])* $name:ident : $ty:ty = $default:expr ),* $(,)?) => {
        /// The open choices of the reproduction. Each can be overridden by name
        /// ([`ReproduceParams::set`]); [`ReproduceParams::entries`] lists them for the report.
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

            /// Sets the parameter `name` from its text form.
            pub fn set(&mut self, name: &str, value: &str) -> Result<(), ParamError> {
                match name {
                    $( stringify!($name) => {
                        self.$name = value.trim().parse::<$ty>().map_err(|_| {
                            ParamError::new(Field::Other(stringify!($name)), value, concat!("must parse as ", stringify!($ty)))
                        })?;
                    } )*
                    _ => {
                        let known: Vec<&str> = vec![$(stringify!($name)),*];
                        return Err(ParamError::new(Field::Other("parameter"), name, format!("unknown parameter; known: {}", known.join(", "))));
                    }
                }
                self.validate()
            }
        }
    };
}

reproduce_params! {
    /// Integration scheme of every figure's runs: symplectic, euler (the paper's) or exact (the convergence study always runs all three).
    scheme: Scheme = Scheme::Symplectic,
    /// Time step of every fixed-step run except the resonance sweeps (with scheme = exact, the sample interval is dt × the figure's stride).
    dt: f64 = 1e-3,
    /// Displacement of the free node at the start of Fig. 3 (released from ±this).
    fig3_start: f64 = 2.0,
    /// Duration of the Fig. 3 runs.
    fig3_t_end: f64 = 30.0,
    /// How far the head node is pushed back at the start of Figs. 4, 6 and 7 ("almost fully compressed").
    compression: f64 = 2.0,
    /// Duration of the Fig. 4A/4B and Fig. 6 runs.
    fig4_t_end: f64 = 60.0,
    /// Step of the damping grid of Fig. 4C (from 0 to fig4c_zeta_max).
    fig4c_zeta_step: f64 = 0.05,
    /// Largest damping ratio of Fig. 4C.
    fig4c_zeta_max: f64 = 2.0,
    /// Longest a Fig. 4C wave may run before its movements are counted (overdamped waves never stop exactly).
    fig4c_t_max: f64 = 100.0,
    /// Lowest drive frequency of Fig. 5.
    fig5_omega_min: f64 = 0.05,
    /// Highest drive frequency of Fig. 5.
    fig5_omega_max: f64 = 2.2,
    /// Number of drive frequencies of Fig. 5.
    fig5_points: usize = 120,
    /// Drive cycles averaged over at each frequency (the paper: 100).
    fig5_cycles: f64 = 100.0,
    /// Time step of the resonance sweeps.
    fig5_dt: f64 = 5e-3,
    /// Drive amplitude F on the tail.
    fig5_amplitude: f64 = 1.0,
    /// Forward/backward friction ratio of Fig. 5B (with gamma = 0.9, gamma_ks = 0.1).
    fig5b_gamma_fb: f64 = 0.4,
    /// Feedback gain of Fig. 6.
    fig6_beta: f64 = 0.105,
    /// Muscle limit d of Fig. 6 (the paper does not state it; inf = no saturation).
    fig6_d: f64 = 0.1,
    /// Forward/backward friction ratio of Fig. 6 ("as in Fig. 4A": the caption says 0.9, the text 0.4; with 0.9 and d = 0.1 the middle segments never move).
    fig6_gamma_fb: f64 = 0.4,
    /// Window over which Fig. 7 measures the change in total energy.
    fig7_window: f64 = 40.0,
    /// Largest gain of the Fig. 7 sweeps.
    fig7_beta_max: f64 = 0.4,
    /// Number of gains on the Fig. 7A grid.
    fig7_points: usize = 41,
    /// Saturating muscle limit of Fig. 7A.
    fig7_d: f64 = 0.1,
    /// Muscle limit d of Fig. 7B (inf = no saturation).
    fig7b_d: f64 = f64::INFINITY,
    /// Continuous locomotion (Figs. 6, 7B): in the last fig7_tail_fraction of the window every node slides and the centre of mass advances.
    fig7_tail_fraction: f64 = 0.25,
    /// Largest time step of the convergence study (steps run 1, 2, 5 per decade down to convergence_dt_min).
    convergence_dt_max: f64 = 1e-1,
    /// Smallest time step of the convergence study.
    convergence_dt_min: f64 = 1e-5,
    /// Observed orders are fitted over the steps at most this large (the asymptotic range).
    convergence_fit_dt_max: f64 = 2e-4,
    /// Duration of the convergence study's runs (its errors are of the state at this time).
    convergence_t_end: f64 = 40.0,
}

impl ReproduceParams {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive = [
            ("dt", self.dt),
            ("fig3_start", self.fig3_start),
            ("fig3_t_end", self.fig3_t_end),
            ("compression", self.compression),
            ("fig4_t_end", self.fig4_t_end),
            ("fig4c_zeta_step", self.fig4c_zeta_step),
            ("fig4c_t_max", self.fig4c_t_max),
            ("fig5_omega_min", self.fig5_omega_min),
            ("fig5_cycles", self.fig5_cycles),
            ("fig5_dt", self.fig5_dt),
            ("fig7_window", self.fig7_window),
            ("fig7_beta_max", self.fig7_beta_max),
            ("convergence_dt_max", self.convergence_dt_max),
            ("convergence_dt_min", self.convergence_dt_min),
            ("convergence_t_end", self.convergence_t_end),
            ("convergence_fit_dt_max", self.convergence_fit_dt_max),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamError::new(
                    Field::Other(name),
                    v,
                    "must be finite and > 0",
                ));
            }
        }
        if self.fig5_omega_max <= self.fig5_omega_min {
            return Err(ParamError::new(
                Field::Other("fig5_omega_max"),
                self.fig5_omega_max,
                "must exceed fig5_omega_min",
            ));
        }
        if self.fig5_points < 2 || self.fig7_points < 2 {
            return Err(ParamError::new(
                Field::Other("fig5_points/fig7_points"),
                self.fig5_points.min(self.fig7_points),
                "must be >= 2",
            ));
        }
        for (name, d) in [
            ("fig6_d", self.fig6_d),
            ("fig7_d", self.fig7_d),
            ("fig7b_d", self.fig7b_d),
        ] {
            if d.is_nan() || d < 0.0 {
                return Err(ParamError::new(
                    Field::Other(name),
                    d,
                    "must be >= 0 (inf allowed)",
                ));
            }
        }
        if self.convergence_dt_min > self.convergence_dt_max {
            return Err(ParamError::new(
                Field::Other("convergence_dt_min"),
                self.convergence_dt_min,
                format!(
                    "must not exceed convergence_dt_max = {}",
                    self.convergence_dt_max
                ),
            ));
        }
        if self.convergence_dt_max > self.convergence_t_end {
            return Err(ParamError::new(
                Field::Other("convergence_dt_max"),
                self.convergence_dt_max,
                format!(
                    "must not exceed convergence_t_end = {}",
                    self.convergence_t_end
                ),
            ));
        }
        if self.convergence_t_end / self.convergence_dt_min > 1e9 {
            return Err(ParamError::new(
                Field::Other("convergence_dt_min"),
                self.convergence_dt_min,
                "convergence_t_end / convergence_dt_min must be at most 1e9 steps",
            ));
        }
        if !(self.fig7_tail_fraction > 0.0 && self.fig7_tail_fraction <= 1.0) {
            return Err(ParamError::new(
                Field::Other("fig7_tail_fraction"),
                self.fig7_tail_fraction,
                "must lie in (0, 1]",
            ));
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
