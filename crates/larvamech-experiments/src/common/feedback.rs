//! The positive-feedback experiments of Figs. 6 and 7 (docs/model.md §2, §6): the whole body
//! from the Fig. 4A start under `u = clamp(-β ṡ, 0, d)`, and the change in its total energy.

use super::build::{body, head_compressed, settings};
use super::run::{Ctx, simulate};
use crate::Error;
use larvamech::{FrictionParams, ModelParams, PositiveFeedback, RunResult, Topology, Trajectory};

/// A positive-feedback run from the Fig. 4A start.
#[derive(Clone, Copy)]
pub(crate) struct FeedbackCase {
    pub friction: FrictionParams,
    pub zeta: f64,
    pub beta: f64,
    pub d: f64,
    pub topology: Topology,
}

/// Runs a [`FeedbackCase`] for `t_end` (the figure's scheme and step, a sample every 10 steps).
pub(crate) fn feedback_run(
    ctx: &Ctx<'_>,
    c: FeedbackCase,
    t_end: f64,
    record: bool,
) -> Result<(RunResult, Trajectory), Error> {
    let p = ctx.p;
    simulate(
        ctx,
        ModelParams {
            body: body(11, c.topology, vec![]),
            friction: c.friction,
            zeta: c.zeta,
            muscle_limit: c.d,
            ..ModelParams::default()
        },
        &PositiveFeedback::new(c.beta)?,
        head_compressed(11, p.compression),
        vec![0.0; 11],
        settings(p.scheme, p.dt, t_end, 10, false),
        record,
    )
}

/// Change in total energy `K + U` over the Fig. 7 window for the reading's body, or NaN if the run
/// diverged.
pub(crate) fn delta_e(
    ctx: &Ctx<'_>,
    f: FrictionParams,
    zeta: f64,
    beta: f64,
    d: f64,
) -> Result<f64, Error> {
    let (r, _) = feedback_run(
        ctx,
        FeedbackCase {
            friction: f,
            zeta,
            beta,
            d,
            topology: ctx.p.link,
        },
        ctx.p.fig7_window,
        false,
    )?;
    if r.divergence().is_some() {
        return Ok(f64::NAN);
    }
    Ok(r.energy.kinetic + r.energy.elastic - r.energy.initial)
}
