//! Fig. 5: resonance — mean drive power against drive frequency for six damping ratios, without
//! friction (5A) and with it (5B), and the claims about where the peaks sit and how damping and
//! friction shape them.

use crate::common::{
    Ctx, FIG5_ZETAS, fmt_list, friction, fwhm, linspace, long_table, mode_frequencies, param,
    peaks, power_curves, series,
};
use crate::{Claim, Error, Figure, Panel, Series, Table};
use larvamech::{FrictionParams, Topology};

/// The sweep behind one resonance figure.
struct Resonance {
    omegas: Vec<f64>,
    /// One curve of mean power per damping ratio of [`FIG5_ZETAS`].
    curves: Vec<Vec<f64>>,
    /// The normal-mode frequencies of the reading's body.
    modes: Vec<f64>,
}

fn sweep(ctx: &Ctx<'_>, f: FrictionParams) -> Result<Resonance, Error> {
    let (omegas, curves) = power_curves(ctx, f)?;
    Ok(Resonance {
        omegas,
        curves,
        modes: mode_frequencies(ctx.p.link)?,
    })
}

/// The frictionless claims: peaks at the normal modes; damping lowers and broadens them.
fn frictionless_claims(r: &Resonance) -> Vec<Claim> {
    let (omegas, curves, modes) = (&r.omegas, &r.curves, &r.modes);
    let spacing = omegas[1] - omegas[0];
    let light = &curves[0];
    let pk = peaks(omegas, light);
    let top = light.iter().cloned().fold(0.0, f64::max);
    let major: Vec<(f64, f64)> = pk.into_iter().filter(|(_, y)| *y > 0.02 * top).collect();
    let errors: Vec<f64> = major
        .iter()
        .map(|(w, _)| {
            modes
                .iter()
                .map(|m| (w - m).abs() / m)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let within = errors
        .iter()
        .all(|&e| e <= 0.02_f64.max(spacing / modes[0]));
    let largest_error = errors.iter().cloned().fold(0.0, f64::max);
    let peaks_claim = Claim::new(
        "power_peaks_at_normal_modes",
        "Without friction, mean drive power peaks at the normal-mode frequencies.",
        format!(
            "ζ = 0.005: peaks at ω = {} ; mode frequencies {} ; largest relative distance {:.3} (grid spacing {:.4})",
            fmt_list(&major.iter().map(|(w, _)| (w * 1e4).round() / 1e4).collect::<Vec<_>>()),
            fmt_list(&modes.iter().map(|w| (w * 1e4).round() / 1e4).collect::<Vec<_>>()),
            largest_error,
            spacing
        ),
        within && !major.is_empty(),
    )
    .with_value("peaks", major.len() as f64)
    .with_value("largest_relative_distance", largest_error);
    let heights: Vec<f64> = curves
        .iter()
        .map(|c| c.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
        .collect();
    let widths: Vec<f64> = curves.iter().map(|c| fwhm(omegas, c)).collect();
    let lowered = heights.windows(2).all(|h| h[1] <= h[0]);
    let broadened = widths[0] <= widths[3] && widths[3] <= widths[5];
    let mut damping_claim = Claim::new(
        "damping_lowers_and_broadens_peaks",
        "Damping lowers and broadens the resonance peaks.",
        format!(
            "highest mean power by ζ: {}; width at half maximum of the highest peak: {}",
            FIG5_ZETAS
                .iter()
                .zip(&heights)
                .map(|(z, h)| format!("{z}: {h:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            FIG5_ZETAS
                .iter()
                .zip(&widths)
                .map(|(z, w)| format!("{z}: {w:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        lowered && broadened,
    );
    for ((z, h), w) in FIG5_ZETAS.iter().zip(&heights).zip(&widths) {
        damping_claim = damping_claim
            .with_value(format!("height_zeta_{z}"), *h)
            .with_value(format!("width_zeta_{z}"), *w);
    }
    vec![peaks_claim, damping_claim]
}

/// The figure itself: the curves, their table, and the prose.
fn resonance_figure(
    ctx: &Ctx<'_>,
    id: &str,
    f: FrictionParams,
    r: &Resonance,
    claims: Vec<Claim>,
) -> Figure {
    let p = ctx.p;
    let s: Vec<Series> = FIG5_ZETAS
        .iter()
        .zip(&r.curves)
        .map(|(z, c)| series(format!("ζ = {z}"), r.omegas.clone(), c.clone()))
        .collect();
    let with_friction = f.gamma > 0.0;
    Figure {
        id: id.into(),
        title: if with_friction { "Mean drive power against frequency, with friction".into() } else { "Mean drive power against frequency, no friction".into() },
        caption: format!(
            "Mean power delivered by F cos(ωt) on the tail (F = {}) over {} cycles, against ω, for ζ ∈ {{0.005, 0.025, 0.05, 0.5, 1, 2}}; {} Normal-mode frequencies are marked.",
            p.fig5_amplitude,
            p.fig5_cycles,
            if with_friction { format!("friction γ = 0.9, γ_fb = {}, γ_ks = 0.1.", f.gamma_fb) } else { "no friction.".into() }
        ),
        comparison: "Each run starts at rest, so light damping includes its start-up transient, as in the paper's finite 100-cycle average.".into(),
        parameters: vec![
            param("cycles", p.fig5_cycles),
            param("omega", format!("{} to {} ({} points)", p.fig5_omega_min, p.fig5_omega_max, p.fig5_points)),
            param("dt", p.fig5_dt),
            param("amplitude", p.fig5_amplitude),
        ],
        tables: vec![long_table(&format!("{id}_power"), "omega", "mean_power", &s)],
        panels: vec![Panel::Lines {
            title: "Mean drive power".into(),
            x_label: "drive frequency ω (1/t_c)".into(),
            y_label: "mean power".into(),
            series: s,
            x_bands: vec![],
            x_marks: r.modes.clone(),
            log_y: true,
            log_x: false,
        }],
        claims,
    }
}

pub(crate) fn fig5a(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let f = FrictionParams::none();
    let r = sweep(ctx, f)?;
    let claims = frictionless_claims(&r);
    Ok(resonance_figure(ctx, "fig5a", f, &r, claims))
}

/// The points Fig. 5B's claim needs: on the sweep grid at ζ = 0.05, the frictionless body at
/// F = 1 (it is linear: its power at F is F² times that) and the body with friction at F.
fn fig5b_points(p: &crate::ReproduceParams) -> Vec<super::fig5c::Point> {
    let f = friction(p.fig5b_gamma_fb, 0.1);
    linspace(p.fig5_omega_min, p.fig5_omega_max, p.fig5_points)
        .into_iter()
        .flat_map(|w| {
            [
                (p.link, FrictionParams::none(), FIG5_ZETAS[2], 1.0, w),
                (p.link, f, FIG5_ZETAS[2], p.fig5_amplitude, w),
            ]
        })
        .collect()
}

/// Runs what the readings of Fig. 5B's claim need as few batches (they differ only in link and
/// amplitude).
pub(crate) fn fig5b_prefetch(
    ctx: &Ctx<'_>,
    readings: &[crate::ReproduceParams],
) -> Result<(), Error> {
    let points: Vec<super::fig5c::Point> = readings.iter().flat_map(fig5b_points).collect();
    super::fig5c::powers(ctx, &points)?;
    let mut links: Vec<Topology> = readings.iter().map(|r| r.link).collect();
    links.dedup();
    let mut amps: Vec<f64> = readings.iter().map(|r| r.fig5_amplitude).collect();
    amps.sort_by(f64::total_cmp);
    amps.dedup();
    super::fig5c::peak_widths(ctx, &links, &amps)?;
    Ok(())
}

/// Fig. 5B's claim: friction lowers the peaks without broadening them and adds a peak near
/// zero frequency (the ζ = 0.05 curves with and without friction, and the lowest-mode peak on
/// Fig. 5C's fine grid, edges interpolated).
pub(crate) fn fig5b_claims(ctx: &Ctx<'_>) -> Result<Vec<Claim>, Error> {
    let p = ctx.p;
    let omegas = linspace(p.fig5_omega_min, p.fig5_omega_max, p.fig5_points);
    let power = super::fig5c::powers(ctx, &fig5b_points(p))?;
    let f2 = p.fig5_amplitude * p.fig5_amplitude;
    let free_curve: Vec<f64> = power.iter().step_by(2).map(|v| f2 * v).collect();
    let fric: Vec<f64> = power.iter().skip(1).step_by(2).copied().collect();
    let top_free = free_curve.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let top_fric = fric.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let (_, _, widths) = super::fig5c::peak_widths(ctx, &[p.link], &[p.fig5_amplitude])?;
    let w = widths[0];
    let low = omegas.iter().position(|&w| w >= 0.25).unwrap_or(1);
    let low_max = |c: &[f64]| c[..low].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let low_gain = low_max(&fric) > low_max(&free_curve);
    let lowered = top_fric < top_free;
    let not_broadened = w.ratio() <= 1.25;
    let claim = Claim::new(
        "friction_lowers_without_broadening",
        "Friction lowers the resonance peaks without broadening them, and adds a peak near zero frequency.",
        format!(
            "{} link, F = {}, ζ = 0.05: highest power {top_free:.3} without friction, {top_fric:.3} with ({}); half-maximum width of the lowest-mode peak (ω₁ = {:.4}, {} points over ±20 %, edges interpolated) {:.4} without, {:.4} with, ratio {:.3} ({}; the damping ratio that lowers the frictionless peak as much is {:.3}, width {:.4}); below ω = 0.25 friction {} the power (largest {:.2e} vs {:.2e})",
            p.link,
            p.fig5_amplitude,
            if lowered { "lowered" } else { "not lowered" },
            super::fig5c::lowest_mode(p.link)?,
            p.fig5c_points,
            w.width_frictionless,
            w.width_friction,
            w.ratio(),
            if not_broadened { "not broadened beyond 25 %" } else { "broadened" },
            w.zeta_equivalent,
            w.width_equivalent,
            if low_gain { "raises" } else { "does not raise" },
            low_max(&fric),
            low_max(&free_curve),
        ),
        lowered && not_broadened && low_gain,
    )
    .with_value("top_power_frictionless", top_free)
    .with_value("top_power_friction", top_fric)
    .with_value("width_frictionless", w.width_frictionless)
    .with_value("width_friction", w.width_friction)
    .with_value("width_ratio", w.ratio())
    .with_value("zeta_equivalent", w.zeta_equivalent)
    .with_value("low_power_frictionless", low_max(&free_curve))
    .with_value("low_power_friction", low_max(&fric));
    Ok(vec![claim])
}

pub(crate) fn fig5b(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let f = friction(p.fig5b_gamma_fb, 0.1);
    let r = sweep(ctx, f)?;
    let claims = fig5b_claims(ctx)?;
    let mut fig = resonance_figure(ctx, "fig5b", f, &r, claims);
    let (grids, curves, _) = super::fig5c::peak_widths(ctx, &[p.link], &[p.fig5_amplitude])?;
    let f2 = p.fig5_amplitude * p.fig5_amplitude;
    fig.tables.push(Table {
        name: "fig5b_lowest_mode_peak".into(),
        columns: vec![
            "omega".into(),
            "power_no_friction".into(),
            "power_friction".into(),
        ],
        rows: grids[0]
            .iter()
            .zip(curves[0].iter().zip(&curves[1]))
            .map(|(w, (a, b))| vec![*w, f2 * a, *b])
            .collect(),
        text: vec![],
    });
    Ok(fig)
}
