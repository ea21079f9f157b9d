//! Fig. 7: the energy balance of positive feedback — the change in total energy over a window
//! against the gain β, with and without a saturating muscle (7A), and the gain at which it
//! vanishes, for five damping ratios and four friction pairs, where locomotion is continuous
//! there (7B).

use crate::common::{
    Ctx, FeedbackCase, continuous, delta_e, feedback_run, first_root, friction, linspace,
    long_table, param, series,
};
use crate::{Claim, Error, Figure, Panel, Series, Table};
use rayon::prelude::*;

/// The readings of Fig. 7A: its body and start with `d = ∞` and with `d = fig7_d`.
pub(crate) fn fig7a_readings(p: &crate::ReproduceParams) -> Vec<super::fig7c::EnergyReading> {
    [f64::INFINITY, p.fig7_d]
        .map(|d| super::fig7c::EnergyReading {
            link: p.link,
            d,
            gamma_fb: p.gamma_fb,
            compression: p.compression,
            window: p.fig7_window,
        })
        .to_vec()
}

pub(crate) fn fig7a(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let limits = [f64::INFINITY, p.fig7_d];
    // The root search Figs. 6 and 7C share: ΔE on the root grid, the first upward sign change,
    // bisection to the tolerance.
    let search = super::fig7c::RootSearch::of(p);
    let (betas, curves, roots) =
        super::fig7c::energy_change_roots(ctx, &search, &fig7a_readings(p))?;
    let crossings = |c: &[f64]| {
        c.windows(2)
            .filter(|w| w[0].is_finite() && w[1].is_finite() && (w[0] < 0.0) != (w[1] < 0.0))
            .count()
    };
    let s: Vec<Series> = ["d = ∞".to_string(), format!("d = {}", p.fig7_d)]
        .into_iter()
        .zip(&curves)
        .map(|(n, c)| series(n, betas.clone(), c.clone()))
        .collect();
    let inf = &curves[0];
    let pos: Vec<(f64, f64)> = betas
        .iter()
        .zip(inf)
        .filter(|(_, e)| e.is_finite() && **e > 0.0)
        .map(|(b, e)| (*b, e.ln()))
        .collect();
    let growth = if pos.len() >= 3 {
        let (b0, l0) = pos[pos.len() / 2];
        let (b1, l1) = *pos.last().unwrap();
        (l1 - l0) / (b1 - b0)
    } else {
        f64::NAN
    };
    let sat = &curves[1];
    let sat_top = sat
        .iter()
        .cloned()
        .filter(|e| e.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let inf_top = inf
        .iter()
        .cloned()
        .filter(|e| e.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let claims = vec![
        Claim::new(
            "delta_e_exponential_unsaturated_saturating_with_d",
            "ΔE grows exponentially with β when d = ∞ and saturates when d = 0.1.",
            format!(
                "{} link, γ_fb = {}, head pushed back by {}, window {}: d = ∞: d ln ΔE / dβ ≈ {growth:.1} over the upper half of the grid, largest ΔE {inf_top:.3e}; d = {}: largest ΔE {sat_top:.3}",
                p.link, p.gamma_fb, p.compression, p.fig7_window, p.fig7_d
            ),
            growth.is_finite() && growth > 5.0 && sat_top < inf_top,
        )
        .with_value("growth_rate_d_inf", growth)
        .with_value("largest_delta_e_d_inf", inf_top)
        .with_value("largest_delta_e_d_sat", sat_top),
        Claim::new(
            "zero_energy_gain",
            "Some β gives ΔE = 0 (the paper: β = 0.105).",
            format!(
                "{} link, γ_fb = {}, head pushed back by {}, window {}: root of ΔE(β) (bisected to {:e}): d = ∞: {}; d = {}: {}; ΔE changes sign {} time(s) on the d = ∞ grid. The paper's 0.105 depends on its start and window, which it does not state (Fig. 7C: every reading).",
                p.link,
                p.gamma_fb,
                p.compression,
                p.fig7_window,
                search.tol,
                roots[0].map_or("none".into(), |b| format!("{b:.4}")),
                p.fig7_d,
                roots[1].map_or("none".into(), |b| format!("{b:.4}")),
                crossings(inf),
            ),
            roots[0].is_some(),
        )
        .with_value("root_d_inf", roots[0].unwrap_or(f64::NAN))
        .with_value("root_d_sat", roots[1].unwrap_or(f64::NAN))
        .with_value("sign_changes_d_inf", crossings(inf) as f64),
    ];
    Ok(Figure {
        id: "fig7a".into(),
        title: "Change in total energy against feedback gain".into(),
        caption: format!(
            "Change in K + U over a window of {} against β, for d = ∞ and d = {}, parameters of Fig. 4A ({} link, γ_fb = {}, head pushed back by {}); the β with ΔE = 0 is the first upward sign change on the grid, bisected to {:e}.",
            p.fig7_window, p.fig7_d, p.link, p.gamma_fb, p.compression, search.tol
        ),
        comparison: "A diverged run (d = ∞ at high gain) is left out of the curve.".into(),
        parameters: vec![
            param("window", p.fig7_window),
            param("beta", format!("0 to {} step {}", search.max, search.step)),
            param("d", format!("inf, {}", p.fig7_d)),
            param("link", p.link),
            param("gamma_fb", p.gamma_fb),
            param("compression", p.compression),
        ],
        tables: vec![
            long_table("fig7a_delta_e", "beta", "delta_e", &s),
            Table {
                name: "fig7a_roots".into(),
                columns: vec!["d".into(), "beta_zero".into()],
                rows: limits
                    .iter()
                    .zip(&roots)
                    .map(|(d, r)| vec![*d, r.unwrap_or(f64::NAN)])
                    .collect(),
                text: vec![],
            },
        ],
        panels: vec![Panel::Lines {
            title: "ΔE over the window (zero crossings marked)".into(),
            x_label: "feedback gain β".into(),
            y_label: "sign(ΔE) · log10(1 + |ΔE|)".into(),
            // A signed log scale shows both the zero crossing and the exponential growth.
            series: s
                .iter()
                .map(|k| {
                    series(
                        k.name.clone(),
                        k.x.clone(),
                        k.y.iter()
                            .map(|&e| e.signum() * e.abs().ln_1p() / std::f64::consts::LN_10)
                            .collect(),
                    )
                })
                .collect(),
            x_bands: vec![],
            x_marks: roots.iter().flatten().copied().collect(),
            log_y: false,
            log_x: false,
        }],
        claims,
    })
}

pub(crate) fn fig7b(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let zetas = [0.0, 0.25, 0.5, 1.0, 2.0];
    let pairs = [(0.1, 0.4), (0.1, 1.0), (0.9, 0.4), (0.9, 1.0)];
    let jobs: Vec<(f64, (f64, f64))> = zetas
        .iter()
        .flat_map(|&z| pairs.iter().map(move |&q| (z, q)))
        .collect();
    let found: Vec<(f64, bool)> = jobs
        .par_iter()
        .map(|&(zeta, (ks, fb))| {
            let f = friction(fb, ks);
            // Feedback acts only while a segment shortens, so on average it cancels the damping
            // only once β exceeds about 4ζ; search beyond that.
            let betas = linspace(0.0, 4.0 * zeta + p.fig7_beta_max, p.fig7_points);
            let values: Vec<f64> = betas
                .iter()
                .map(|&b| delta_e(ctx, f, zeta, b, p.fig7b_d))
                .collect::<Result<_, Error>>()?;
            Ok(
                match first_root(&betas, &values, &|b| delta_e(ctx, f, zeta, b, p.fig7b_d))? {
                    Some(beta) => {
                        let (_, tr) = feedback_run(
                            ctx,
                            FeedbackCase {
                                friction: f,
                                zeta,
                                beta,
                                d: p.fig7b_d,
                                topology: p.link,
                            },
                            p.fig7_window,
                            true,
                        )?;
                        (beta, continuous(&tr, p.fig7_tail_fraction))
                    }
                    None => (f64::NAN, false),
                },
            )
        })
        .collect::<Result<_, Error>>()?;
    let values: Vec<Vec<f64>> = zetas
        .iter()
        .enumerate()
        .map(|(zi, _)| {
            pairs
                .iter()
                .enumerate()
                .map(|(qi, _)| {
                    let (b, ok) = found[zi * pairs.len() + qi];
                    if ok { b } else { f64::NAN }
                })
                .collect()
        })
        .collect();
    let rows: Vec<Vec<f64>> = jobs
        .iter()
        .zip(&found)
        .map(|((z, (ks, fb)), (b, ok))| vec![*z, *ks, *fb, *b, f64::from(u8::from(*ok))])
        .collect();
    let count = |q: usize| values.iter().filter(|r| !r[q].is_nan()).count();
    let (lowest, highest) = (count(0), count(3));
    let cells = found.iter().filter(|f| f.1).count();
    let claim = Claim::new(
        "feedback_fails_with_high_friction",
        "Positive feedback fails to sustain locomotion when friction is too high.",
        format!(
            "damping ratios (of {}) with continuous locomotion at the ΔE = 0 gain: {} with the least friction (γ_ks, γ_fb) = (0.1, 0.4), {} with the most (0.9, 1.0); {} of {} cells in all",
            zetas.len(),
            lowest,
            highest,
            cells,
            found.len()
        ),
        highest < lowest && highest < zetas.len(),
    )
    .with_value("continuous_least_friction", lowest as f64)
    .with_value("continuous_most_friction", highest as f64)
    .with_value("continuous_cells", cells as f64);
    Ok(Figure {
        id: "fig7b".into(),
        title: "Feedback gain for continuous locomotion".into(),
        caption: format!(
            "For ζ ∈ {{0, 0.25, 0.5, 1, 2}} (rows) and four friction pairs (columns), the β at which ΔE = 0 over a window of {}, drawn black where no β gives continuous locomotion (in the last {} of the window every node slides and the centre of mass advances), d = {}.",
            p.fig7_window, p.fig7_tail_fraction, p.fig7b_d
        ),
        comparison:
            "Continuous locomotion is our operational definition; the paper does not define it."
                .into(),
        parameters: vec![
            param("link", p.link),
            param("window", p.fig7_window),
            param("d", p.fig7b_d),
            param("tail fraction", p.fig7_tail_fraction),
        ],
        tables: vec![Table {
            name: "fig7b_beta".into(),
            columns: vec![
                "zeta".into(),
                "gamma_ks".into(),
                "gamma_fb".into(),
                "beta".into(),
                "continuous".into(),
            ],
            rows,
            text: vec![],
        }],
        panels: vec![Panel::Heatmap {
            title: "β for continuous locomotion".into(),
            x_label: "friction pair (γ_ks, γ_fb)".into(),
            y_label: "ζ".into(),
            x: (0..pairs.len()).map(|q| q as f64).collect(),
            columns: pairs
                .iter()
                .map(|(ks, fb)| format!("({ks}, {fb})"))
                .collect(),
            rows: zetas.iter().map(|z| z.to_string()).collect(),
            values,
            value_label: "β".into(),
        }],
        claims: vec![claim],
    })
}
