//! A controller with memory: a chain of phase oscillators, one per segment, drives a crawl.
//!
//! Each segment `j` has an oscillator of phase `φ_j` and its muscle pulls with
//! `u_j = d·max(0, sin φ_j)` (clamped into `[0, d]` by the model like every command). Neighbours
//! are coupled so that the chain settles into a wave with a fixed phase lag `Δ` between
//! neighbours (Kuramoto coupling with a lag):
//!
//! ```text
//! φ̇_j = ω + κ [sin(φ_{j-1} - φ_j - Δ) + sin(φ_{j+1} - φ_j + Δ)]      (missing neighbours left out)
//! ```
//!
//! With `φ_j = ωt - jΔ` every coupling term vanishes: the peak of contraction reaches segment
//! `j` a time `Δ/ω` after segment `j - 1`, a wave running from the tail (segment 0) to the head,
//! as in a larva crawling forward. The phases are the controller's memory: the integrator
//! advances them once per step (explicit Euler over the step, from the state at its start), and
//! sampling never touches them.
//!
//! Run with `cargo run -p larvamech --example phase_oscillators --release`.

use larvamech::{
    Controller, Model, ModelParams, NoRecord, ParamError, RunResult, RunSettings, State, Topology,
    Trajectory, run,
};

// Standard output through `cli::line`, which ends the example quietly when its reader has gone
// (`| head -1`). (Called by path, not through `say!`: this file is also a module of
// tests/controller_memory.rs, where the macro's `$crate::cli` does not exist and the rest of the
// helpers go unused.)
#[allow(unused_imports, unused_macros)]
#[path = "support/cli.rs"]
mod cli;

/// The oscillator chain (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct PhaseChain {
    /// Angular frequency `ω` of every oscillator.
    pub omega: f64,
    /// Coupling strength `κ`.
    pub coupling: f64,
    /// Phase lag `Δ` between neighbours (the wave's spacing).
    pub lag: f64,
    /// Peak tension `d`.
    pub peak: f64,
}

impl Controller for PhaseChain {
    fn memory_len(&self, model: &Model) -> usize {
        model.segments().len()
    }

    /// The travelling wave itself, `φ_j = -jΔ`: the chain starts locked.
    fn initial_memory(&self, _: &Model, phases: &mut [f64]) {
        for (j, phi) in phases.iter_mut().enumerate() {
            *phi = -(j as f64) * self.lag;
        }
    }

    fn tensions(&self, _: &Model, _: f64, _: &[f64], _: &[f64], phases: &[f64], u: &mut [f64]) {
        for (uj, phi) in u.iter_mut().zip(phases) {
            *uj = self.peak * phi.sin().max(0.0);
        }
    }

    fn advance(&self, _: &Model, _: f64, dt: f64, _: &[f64], _: &[f64], phases: &mut [f64]) {
        // Every rate from the phases at the step's start: the previous oscillator's old phase
        // is carried along, the next one's is not yet overwritten.
        let mut previous: Option<f64> = None;
        for j in 0..phases.len() {
            let phi = phases[j];
            let mut rate = self.omega;
            if let Some(before) = previous {
                rate += self.coupling * (before - phi - self.lag).sin();
            }
            if let Some(&after) = phases.get(j + 1) {
                rate += self.coupling * (after - phi + self.lag).sin();
            }
            previous = Some(phi);
            phases[j] = phi + dt * rate;
        }
    }
}

/// The paper's body (rigid head–tail link, friction `γ = 0.9`, `γ_fb = 0.4`, `γ_ks = 0.1`)
/// driven by `chain` for `t_end` from rest, its samples handed to `trajectory` if given.
pub fn crawl(
    chain: PhaseChain,
    t_end: f64,
    trajectory: Option<&mut Trajectory>,
) -> Result<RunResult, ParamError> {
    let mut params = ModelParams::default();
    params.body.topology = Topology::Rigid;
    params.friction.gamma_fb = 0.4;
    params.muscle_limit = chain.peak;
    let model = Model::new(params)?;
    let initial = State::at_rest(&model);
    let settings = RunSettings {
        t_end,
        record_every: 100,
        ..RunSettings::default()
    };
    match trajectory {
        Some(t) => run(&model, &chain, initial, settings, t),
        None => run(&model, &chain, initial, settings, &mut NoRecord),
    }
}

/// The chain this example runs: a period of 2π/0.5 ≈ 12.6 time units, a quarter-turn lag.
pub const CHAIN: PhaseChain = PhaseChain {
    omega: 0.5,
    coupling: 1.0,
    lag: std::f64::consts::FRAC_PI_4,
    peak: 1.0,
};

#[allow(dead_code)]
fn main() -> Result<(), ParamError> {
    let result = crawl(CHAIN, 200.0, None)?;
    cli::line(format_args!(
        "over {} time units the body moved {:.3} forward ({} node movements, ledger error {:.1e})",
        result.state.t,
        result.centre_of_mass_displacement,
        result.movements(),
        result.energy.balance_error,
    ));
    let phases = &result.state.memory;
    let lags: Vec<String> = phases
        .windows(2)
        .map(|w| format!("{:.3}", w[0] - w[1]))
        .collect();
    cli::line(format_args!(
        "phase lags between neighbours at the end: {}",
        lags.join(" ")
    ));
    Ok(())
}
