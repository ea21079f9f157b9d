//! The resonance experiment of Fig. 5 (docs/model.md §2, §6): a body at rest driven by
//! `F cos(ωt)` on the tail, and the mean power the drive delivers over a whole number of cycles.

use super::build::{body, linspace, settings};
use super::run::{Ctx, run_many};
use crate::Error;
use larvamech::{
    Controller, Drive, FrictionParams, Model, ModelParams, Passive, State, Topology, normal_modes,
};
use rayon::prelude::*;

/// The damping ratios of Figs. 5A and 5B, in legend order.
pub(crate) const FIG5_ZETAS: [f64; 6] = [0.005, 0.025, 0.05, 0.5, 1.0, 2.0];

/// One driven body: its link, the drive amplitude `F`, friction and damping.
#[derive(Clone, Copy)]
pub(crate) struct DriveCase {
    pub topology: Topology,
    pub amplitude: f64,
    pub friction: FrictionParams,
    pub zeta: f64,
}

impl DriveCase {
    /// The Fig. 5 body: the reading's link, driven with `fig5_amplitude`.
    pub(crate) fn fig5(ctx: &Ctx<'_>, friction: FrictionParams, zeta: f64) -> Self {
        DriveCase {
            topology: ctx.p.link,
            amplitude: ctx.p.fig5_amplitude,
            friction,
            zeta,
        }
    }

    /// The model, driven at `omega` on the tail node.
    pub(crate) fn params(&self, omega: f64) -> ModelParams {
        ModelParams {
            body: body(11, self.topology, vec![]),
            friction: self.friction,
            zeta: self.zeta,
            drives: vec![Drive {
                nodes: vec![0],
                amplitude: self.amplitude,
                omega,
                phase: 0.0,
            }],
            ..ModelParams::default()
        }
    }
}

/// Duration of `fig5_cycles` drive cycles at `omega`.
fn duration(ctx: &Ctx<'_>, omega: f64) -> f64 {
    ctx.p.fig5_cycles * std::f64::consts::TAU / omega
}

/// Mean drive power on the `fig5_omega_*` grid for each of [`FIG5_ZETAS`]: the frequencies and
/// one curve per damping ratio.
pub(crate) fn power_curves(
    ctx: &Ctx<'_>,
    f: FrictionParams,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), Error> {
    let p = ctx.p;
    let omegas = linspace(p.fig5_omega_min, p.fig5_omega_max, p.fig5_points);
    // One batch per frequency: the damping ratios share a duration, so they share SIMD lanes
    // (bit for bit what mean_power gives one at a time).
    let by_omega: Vec<Vec<f64>> = omegas
        .par_iter()
        .map(|&omega| {
            let models: Vec<Model> = FIG5_ZETAS
                .iter()
                .map(|&z| Model::new(DriveCase::fig5(ctx, f, z).params(omega)))
                .collect::<Result<_, _>>()?;
            let refs: Vec<&Model> = models.iter().collect();
            let controllers: Vec<&dyn Controller> = vec![&Passive; models.len()];
            let states: Vec<State> = models.iter().map(State::at_rest).collect();
            let results = run_many(
                ctx,
                &refs,
                &controllers,
                &states,
                settings(
                    p.scheme,
                    p.fig5_dt,
                    duration(ctx, omega),
                    u64::MAX / 4,
                    false,
                ),
            )?;
            Ok(results
                .iter()
                .map(|r| r.energy.drive_work / r.state.t)
                .collect())
        })
        .collect::<Result<_, Error>>()?;
    let curves = (0..FIG5_ZETAS.len())
        .map(|z| by_omega.iter().map(|row| row[z]).collect())
        .collect();
    Ok((omegas, curves))
}

/// The distinct nonzero normal-mode frequencies of the 11-node body with this link.
pub(crate) fn mode_frequencies(topology: Topology) -> Result<Vec<f64>, Error> {
    let model = Model::new(ModelParams {
        body: body(11, topology, vec![]),
        ..ModelParams::default()
    })?;
    let mut w: Vec<f64> = normal_modes(&model)
        .omega
        .into_iter()
        // The rigid and open bodies have a zero mode; its computed frequency is rounding.
        .filter(|&w| w > 1e-9)
        .collect();
    w.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    Ok(w)
}
