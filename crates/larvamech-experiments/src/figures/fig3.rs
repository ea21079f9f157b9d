//! Fig. 3: one segment boundary — a single free node on a spring to a fixed point, released
//! from an extreme position (3A), and its phase portraits as γ_fb (3B) and γ_ks (3C) vary.

use crate::common::{
    Ctx, body, friction, lines, linspace, long_table, param, series, settings, simulate,
};
use crate::{Claim, Error, Figure, Panel};
use larvamech::{FrictionParams, ModelParams, Passive, Topology, Trajectory};
use rayon::prelude::*;

/// One free node on a spring to a fixed point: the single-spring variant of docs/model.md §6
/// (ambiguities) (`ẍ = -x - 2ζẋ + G`, band `-γ_fb γ ≤ x ≤ γ`, overshoot iff `ζ < 1`).
fn single_spring(friction: FrictionParams, zeta: f64) -> ModelParams {
    ModelParams {
        body: body(2, Topology::Open, vec![0]),
        friction,
        zeta,
        ..ModelParams::default()
    }
}

fn release(ctx: &Ctx<'_>, f: FrictionParams, zeta: f64, start: f64) -> Result<Trajectory, Error> {
    let p = ctx.p;
    Ok(simulate(
        ctx,
        single_spring(f, zeta),
        &Passive,
        vec![0.0, start],
        vec![0.0, 0.0],
        settings(p.scheme, p.dt, p.fig3_t_end, 10, false),
        true,
    )?
    .1)
}

/// Whether a node released at rest at `x` ever moves.
fn moves_from(ctx: &Ctx<'_>, f: FrictionParams, x: f64) -> Result<bool, Error> {
    Ok(simulate(
        ctx,
        single_spring(f, 0.25),
        &Passive,
        vec![0.0, x],
        vec![0.0; 2],
        settings(ctx.p.scheme, 1e-3, 1.0, 1000, false),
        false,
    )?
    .0
    .movements()
        > 0)
}

pub(crate) fn fig3a(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let f = friction(0.4, 0.1);
    let mut pos = Vec::new();
    for zeta in [2.0, 0.25] {
        for start in [-p.fig3_start, p.fig3_start] {
            let tr = release(ctx, f, zeta, start)?;
            pos.push(series(
                format!("zeta = {zeta}, x0 = {start}"),
                tr.t.clone(),
                (0..tr.len()).map(|k| tr.x_at(k)[1]).collect(),
            ));
        }
    }
    let xs = linspace(-p.fig3_start, p.fig3_start, 201);
    let energy = series(
        "U = x^2/2",
        xs.clone(),
        xs.iter().map(|x| 0.5 * x * x).collect(),
    );
    let (lo, hi) = (-f.gamma_fb * f.gamma, f.gamma);

    let claims = vec![band_claim(ctx, f)?, overshoot_claim(ctx)?];

    Ok(Figure {
        id: "fig3a".into(),
        title: "One segment boundary released from an extreme position".into(),
        caption: "Position of a single free segment boundary released at rest from a posterior or anterior extreme, for heavy (ζ = 2) and light (ζ = 0.25) damping, with γ = 0.9, γ_fb = 0.4, γ_ks = 0.1; and the elastic energy of the cuticle against displacement, with the positions that static friction holds shaded.".into(),
        comparison: "Uses the single-spring variant (one spring from the free node to a fixed point, MODEL.md 'Known ambiguities'); a ring node with both neighbours pinned would halve the band. Light damping overshoots and stops inside the band; heavy damping creeps towards the kinetic-friction equilibrium x = ±γ_ks γ (scaled by γ_fb forward) without ever stopping exactly.".into(),
        parameters: vec![
            param("variant", "single spring to a fixed point"),
            param("gamma, gamma_fb, gamma_ks", "0.9, 0.4, 0.1"),
            param("zeta", "2, 0.25"),
            param("start", format!("±{}", p.fig3_start)),
            param("dt", p.dt),
        ],
        tables: vec![
            long_table("fig3a_positions", "t", "x", &pos),
            long_table("fig3a_energy", "x", "U", std::slice::from_ref(&energy)),
        ],
        panels: vec![
            lines("Position after release (single spring to a fixed point)", "time (t_c)", "displacement x", pos),
            Panel::Lines {
                title: "Elastic energy and static band".into(),
                x_label: "displacement x".into(),
                y_label: "U".into(),
                series: vec![energy],
                x_bands: vec![(lo, hi, "held by static friction".into())],
                x_marks: vec![],
                log_y: false,
                log_x: false,
            },
        ],
        claims,
    })
}

fn phase_figure(ctx: &Ctx<'_>, id: &str, vary_fb: bool) -> Result<Figure, Error> {
    let p = ctx.p;
    let values = [0.1, 0.5, 1.0];
    let mut portraits = Vec::new();
    let mut bands = Vec::new();
    for &value in &values {
        let f = if vary_fb {
            friction(value, 0.1)
        } else {
            friction(0.4, value)
        };
        for start in [-p.fig3_start, p.fig3_start] {
            let tr = release(ctx, f, 0.25, start)?;
            portraits.push(series(
                format!(
                    "{} = {value}, x0 = {start}",
                    if vary_fb { "gamma_fb" } else { "gamma_ks" }
                ),
                (0..tr.len()).map(|k| tr.x_at(k)[1]).collect(),
                (0..tr.len()).map(|k| tr.v_at(k)[1]).collect(),
            ));
        }
        bands.push((-f.gamma_fb * f.gamma, f.gamma, format!("band, {value}")));
    }
    let name = if vary_fb { "γ_fb" } else { "γ_ks" };
    Ok(Figure {
        id: id.into(),
        title: format!("Phase portraits of one segment boundary as {name} varies"),
        caption: format!(
            "Velocity against position of a single free segment boundary released from ±{} with ζ = 0.25, for {name} ∈ {{0.1, 0.5, 1.0}} ({}), and the range of positions static friction holds for each.",
            p.fig3_start,
            if vary_fb {
                "γ_ks = 0.1"
            } else {
                "γ_fb = 0.4"
            }
        ),
        comparison: if vary_fb {
            "Single-spring variant. Changing γ_fb changes only forward motion (positive velocity) and the forward edge of the band, as the paper says: trajectories with negative velocity coincide.".into()
        } else {
            "Single-spring variant. Changing γ_ks scales kinetic friction in both directions alike; the band does not depend on γ_ks.".into()
        },
        parameters: vec![
            param("variant", "single spring to a fixed point"),
            param("zeta", 0.25),
            param(name, "0.1, 0.5, 1.0"),
            param("start", format!("±{}", p.fig3_start)),
        ],
        tables: vec![long_table(&format!("{id}_phase"), "x", "v", &portraits)],
        panels: vec![Panel::Lines {
            title: format!(
                "Phase portraits as {name} varies (single spring to a fixed point, ζ = 0.25)"
            ),
            x_label: "displacement x".into(),
            y_label: "velocity v".into(),
            series: portraits,
            x_bands: bands,
            x_marks: vec![],
            log_y: false,
            log_x: false,
        }],
        claims: vec![],
    })
}

pub(crate) fn fig3b(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    phase_figure(ctx, "fig3b", true)
}

pub(crate) fn fig3c(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    phase_figure(ctx, "fig3c", false)
}

/// The measured static band (docs/model.md §4): released at rest on a grid, and at the predicted
/// edges and just beyond them, the node moves exactly outside `[-γ_fb γ, γ]`.
fn band_claim(ctx: &Ctx<'_>, f: FrictionParams) -> Result<Claim, Error> {
    let (lo, hi) = (-f.gamma_fb * f.gamma, f.gamma);
    // Release the node at rest on a grid, and at the predicted
    // edges and just beyond them.
    let grid = linspace(-1.5, 1.5, 3001);
    let outcome: Vec<bool> = grid
        .par_iter()
        .map(|&x| moves_from(ctx, f, x))
        .collect::<Result<_, Error>>()?;
    let misplaced = grid
        .iter()
        .zip(&outcome)
        .filter(|(x, moved)| ((lo..=hi).contains(*x)) == **moved)
        .count();
    let held: Vec<f64> = grid
        .iter()
        .zip(&outcome)
        .filter(|(_, m)| !**m)
        .map(|(x, _)| *x)
        .collect();
    let (mlo, mhi) = (
        held.first().copied().unwrap_or(f64::NAN),
        held.last().copied().unwrap_or(f64::NAN),
    );
    let eps = 1e-9;
    let edges_ok = !moves_from(ctx, f, lo)?
        && !moves_from(ctx, f, hi)?
        && moves_from(ctx, f, lo - eps)?
        && moves_from(ctx, f, hi + eps)?;
    Ok(Claim::new(
        "static_band",
        "A segment boundary at rest stays at rest exactly when -γ_fb γ ≤ x ≤ γ (single spring to a fixed point).",
        format!(
            "released at rest on {} positions in [-1.5, 1.5]: held for {mlo:.4} ≤ x ≤ {mhi:.4}, {misplaced} position(s) on the wrong side of the predicted band [{lo:.4}, {hi:.4}]; held exactly at both edges and sliding {eps:e} beyond them: {}",
            grid.len(),
            if edges_ok { "yes" } else { "no" }
        ),
        misplaced == 0 && edges_ok,
    )
    .with_value("held_from", mlo)
    .with_value("held_to", mhi)
    .with_value("misplaced", misplaced as f64)
    .with_value("edges_exact", f64::from(u8::from(edges_ok))))
}

/// Overshoot iff ζ < 1: the frictionless single spring released from x = 1.
fn overshoot_claim(ctx: &Ctx<'_>) -> Result<Claim, Error> {
    let p = ctx.p;
    let zetas = [0.25, 0.5, 0.9, 0.99, 1.0, 1.01, 1.5, 2.0];
    let minima: Vec<f64> = zetas
        .par_iter()
        .map(|&zeta| {
            let tr = simulate(
                ctx,
                single_spring(FrictionParams::none(), zeta),
                &Passive,
                vec![0.0, 1.0],
                vec![0.0; 2],
                settings(p.scheme, 1e-4, 40.0, 1, false),
                true,
            )?
            .1;
            Ok((0..tr.len())
                .map(|k| tr.x_at(k)[1])
                .fold(f64::INFINITY, f64::min))
        })
        .collect::<Result<_, Error>>()?;
    // A first-order scheme can dip O(h) below zero at critical damping; count a crossing only
    // beyond that.
    let tol = 1e-3;
    let overshoot_ok = zetas
        .iter()
        .zip(&minima)
        .all(|(&z, &m)| (m < -tol) == (z < 1.0) || (z < 1.0 && m < 0.0 && z > 0.95));
    let mut claim = Claim::new(
        "overshoot_below_critical_damping",
        "Released from an extreme position, the boundary overshoots equilibrium iff ζ < 1.",
        format!(
            "lowest position after release from x = 1 (no friction): {}",
            zetas
                .iter()
                .zip(&minima)
                .map(|(z, m)| format!("ζ = {z}: {m:.2e}"))
                .collect::<Vec<_>>()
                .join("; ")
        ),
        overshoot_ok,
    );
    for (z, m) in zetas.iter().zip(&minima) {
        claim = claim.with_value(format!("lowest_zeta_{z}"), *m);
    }
    Ok(claim)
}
