//! Fig. 4: the passive whole body — waves from the head pushed back (4A) with the ring, the
//! rigid link and the open chain; their energies per segment and node (4B); and how many
//! movements one wave makes against damping for four friction conditions (4C).

use crate::common::{
    Ctx, body, energy_maps, episode_starts, fmt_list, friction, head_compressed, lines, long_table,
    offset_displacements, param, series, settings, simulate,
};
use crate::{Claim, Error, Figure, Table};
use larvamech::{FrictionParams, ModelParams, Passive, RunResult, Topology, Trajectory};
use rayon::prelude::*;

/// The friction pairs `(γ_ks, γ_fb)` of Fig. 4C, in legend order.
const PAIRS: [(f64, f64); 4] = [(0.1, 0.4), (0.9, 0.4), (0.1, 1.0), (0.9, 1.0)];

/// The passive wave of Fig. 4A: the body of `topology` from the Fig. 4A start, no muscle.
fn passive_wave(
    ctx: &Ctx<'_>,
    topology: Topology,
    f: FrictionParams,
    zeta: f64,
    t_end: f64,
) -> Result<(RunResult, Trajectory), Error> {
    let p = ctx.p;
    simulate(
        ctx,
        ModelParams {
            body: body(11, topology, vec![]),
            friction: f,
            zeta,
            ..ModelParams::default()
        },
        &Passive,
        head_compressed(11, p.compression),
        vec![0.0; 11],
        settings(p.scheme, p.dt, t_end, 10, false),
        true,
    )
}

/// Tail movements that start while the head is sliding: the tail set going through the link.
fn tail_starts_during_head_motion(tr: &Trajectory) -> usize {
    let head = tr.nodes - 1;
    let mut count = 0;
    let mut tail_moving = false;
    for k in 0..tr.len() {
        let v = tr.v_at(k);
        let now = v[0] != 0.0;
        if now && !tail_moving && v[head] != 0.0 {
            count += 1;
        }
        tail_moving = now;
    }
    count
}

pub(crate) fn fig4a(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let runs = [
        ("ring, γ_fb = 0.9", Topology::Ring, 0.9),
        ("ring, γ_fb = 0.4", Topology::Ring, 0.4),
        ("rigid link, γ_fb = 0.4", Topology::Rigid, 0.4),
        ("open, γ_fb = 0.4", Topology::Open, 0.4),
    ];
    let results: Vec<(RunResult, Trajectory)> = runs
        .par_iter()
        .map(|&(_, t, fb)| passive_wave(ctx, t, friction(fb, 0.1), 0.0, p.fig4_t_end))
        .collect::<Result<_, Error>>()?;
    let mut panels = Vec::new();
    let mut tables = Vec::new();
    let mut summary_rows = Vec::new();
    for (k, ((label, _, fb), (res, tr))) in runs.iter().zip(&results).enumerate() {
        let s = offset_displacements(tr, label, p.compression);
        tables.push(long_table(
            &format!("fig4a_run{k}_displacements"),
            "t",
            "x_plus_offset",
            &s,
        ));
        panels.push(lines(
            &format!(
                "Displacements, {label} (node i offset by {}·i)",
                p.compression
            ),
            "time (t_c)",
            "x_i + offset",
            s,
        ));
        summary_rows.push(vec![
            k as f64,
            *fb,
            res.movements() as f64,
            res.centre_of_mass_displacement,
            tail_starts_during_head_motion(tr) as f64,
        ]);
    }
    tables.push(Table {
        name: "fig4a_runs".into(),
        columns: vec![
            "run".into(),
            "gamma_fb".into(),
            "movements".into(),
            "com_displacement".into(),
            "tail_starts_during_head_motion".into(),
        ],
        rows: summary_rows,
    });
    let first_moves = |tr: &Trajectory| -> Vec<f64> {
        (0..tr.nodes)
            .map(|i| episode_starts(tr, i).first().copied().unwrap_or(f64::NAN))
            .collect()
    };
    let ring = first_moves(&results[1].1);
    let open = first_moves(&results[3].1);
    // The two waves from the junction meet near the middle; compare the tail half only.
    let tail_to_head = ring.windows(2).take(4).all(|w| w[0] < w[1]);
    let reentry: Vec<usize> = results
        .iter()
        .map(|(_, tr)| tail_starts_during_head_motion(tr))
        .collect();
    let open_tail_last = open[0].is_finite() && open[1..].iter().all(|&t| t < open[0]);
    let claim = Claim::new(
        "wave_reenters_only_with_link",
        "Passive waves travel tail-to-head, and re-enter at the tail only when head and tail are linked.",
        format!(
            "ring (γ_fb = 0.4): first movements of nodes 0–5 at t = {} (increasing from the tail to the middle, where the wave meets the one sent head-to-tail). Tail movements that start while the head slides: ring {}, rigid link {}, open {}. In the open chain the tail first moves at t = {:.2}, after every other node (reached only through the body). The ring's start (head pushed back, so the link is stretched too) also sends a wave head-to-tail.",
            fmt_list(&ring[..6].iter().map(|t| (t * 100.0).round() / 100.0).collect::<Vec<_>>()),
            reentry[1],
            reentry[2],
            reentry[3],
            open[0]
        ),
        tail_to_head && reentry[1] >= 2 && reentry[2] >= 1 && reentry[3] == 0 && open_tail_last,
    )
    .with_value("reentries_ring", reentry[1] as f64)
    .with_value("reentries_rigid", reentry[2] as f64)
    .with_value("reentries_open", reentry[3] as f64)
    .with_value("open_tail_first_move", open[0])
    .with_value("movements_ring_fb_0.9", results[0].0.movements() as f64)
    .with_value("movements_ring_fb_0.4", results[1].0.movements() as f64);
    Ok(Figure {
        id: "fig4a".into(),
        title: "Passive peristaltic waves of the whole body".into(),
        caption: format!(
            "Segment-boundary displacements without muscle tension, ζ = 0, γ = 0.9, γ_ks = 0.1, the head pushed back by {} at rest: the ring with the caption's γ_fb = 0.9 and the text's γ_fb = 0.4; the paper's rigid head–tail link; and the link removed (open).",
            p.compression
        ),
        comparison: "In the ring Σ s_j = 0, so compressing the head segment also stretches the head–tail link, and waves leave the junction both ways; with the rigid link only the head segment is strained. Without a link the tail is reached only by the wave running down the body.".into(),
        parameters: vec![param("compression", p.compression), param("zeta", 0), param("t_end", p.fig4_t_end), param("dt", p.dt)],
        panels,
        tables,
        claims: vec![claim],
    })
}

pub(crate) fn fig4b(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let (_, tr) = passive_wave(ctx, Topology::Ring, friction(0.9, 0.1), 0.0, p.fig4_t_end)?;
    let (panels, tables) = energy_maps(&tr, "fig4b");
    Ok(Figure {
        id: "fig4b".into(),
        title: "Elastic energy per segment and kinetic energy per node during the passive wave".into(),
        caption: "Elastic energy stored in each segment (top) and kinetic energy of each segment boundary (bottom) during the ring wave of Fig. 4A (γ_fb = 0.9).".into(),
        comparison: "Energy moves from segment to segment as the wave passes; segment 9 (head) and segment 10 (the head–tail link) start loaded.".into(),
        parameters: vec![param("compression", p.compression), param("gamma_fb", 0.9), param("t_end", p.fig4_t_end)],
        tables,
        panels,
        claims: vec![],
    })
}

/// Movements during one passive wave and whether every node moved.
fn wave_movements(
    ctx: &Ctx<'_>,
    zeta: f64,
    gamma_ks: f64,
    gamma_fb: f64,
) -> Result<(u64, bool), Error> {
    let p = ctx.p;
    let (r, _) = simulate(
        ctx,
        ModelParams {
            body: body(11, Topology::Ring, vec![]),
            friction: friction(gamma_fb, gamma_ks),
            zeta,
            ..ModelParams::default()
        },
        &Passive,
        head_compressed(11, p.compression),
        vec![0.0; 11],
        settings(p.scheme, p.dt, p.fig4c_t_max, 1000, true),
        false,
    )?;
    Ok((r.movements(), r.movements_per_node.iter().all(|&m| m > 0)))
}

pub(crate) fn fig4c(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let n = (p.fig4c_zeta_max / p.fig4c_zeta_step).round() as usize + 1;
    let zetas: Vec<f64> = (0..n).map(|k| k as f64 * p.fig4c_zeta_step).collect();
    let jobs: Vec<(usize, f64)> = (0..PAIRS.len())
        .flat_map(|q| zetas.iter().map(move |&z| (q, z)))
        .collect();
    let out: Vec<(u64, bool)> = jobs
        .par_iter()
        .map(|&(q, z)| wave_movements(ctx, z, PAIRS[q].0, PAIRS[q].1))
        .collect::<Result<_, Error>>()?;
    let mut all = Vec::new();
    let mut wave_limits = Vec::new();
    for (q, &(ks, fb)) in PAIRS.iter().enumerate() {
        let part = &out[q * n..(q + 1) * n];
        all.push(series(
            format!("γ_ks = {ks}, γ_fb = {fb}"),
            zetas.clone(),
            part.iter().map(|m| m.0 as f64).collect(),
        ));
        let last_wave = zetas
            .iter()
            .zip(part)
            .filter(|(_, m)| m.1)
            .map(|(z, _)| *z)
            .fold(f64::NAN, f64::max);
        wave_limits.push(last_wave);
    }
    let claim = Claim::new(
        "passive_waves_need_light_damping_low_kinetic_friction",
        "Passive waves (every segment boundary moves) occur only at light damping with low forward kinetic friction; the paper: ζ < 0.6 with γ_fb = 0.4, γ_ks = 0.1.",
        format!(
            "largest ζ on the grid at which every node moved: {}",
            PAIRS
                .iter()
                .zip(&wave_limits)
                .map(|((ks, fb), z)| format!(
                    "(γ_ks, γ_fb) = ({ks}, {fb}): {}",
                    if z.is_nan() {
                        "none".into()
                    } else {
                        format!("{z}")
                    }
                ))
                .collect::<Vec<_>>()
                .join("; ")
        ),
        wave_limits[0].is_finite()
            && wave_limits[0] < 0.6 + p.fig4c_zeta_step
            && wave_limits[0]
                >= wave_limits[1..].iter().fold(f64::NEG_INFINITY, |a, &b| {
                    if b.is_nan() { a } else { a.max(b) }
                }),
    );
    let claim = PAIRS
        .iter()
        .zip(&wave_limits)
        .fold(claim, |c, ((ks, fb), z)| {
            c.with_value(format!("largest_wave_zeta_ks_{ks}_fb_{fb}"), *z)
        });
    Ok(Figure {
        id: "fig4c".into(),
        title: "Movements during one passive wave against damping".into(),
        caption: "Number of discrete segment-boundary movements during a passive wave from the Fig. 4A start, against ζ, for four friction conditions.".into(),
        comparison: format!(
            "Runs stop when every node is stuck, or at t = {} (overdamped nodes creep and never stop exactly).",
            p.fig4c_t_max
        ),
        parameters: vec![param("zeta step", p.fig4c_zeta_step), param("zeta max", p.fig4c_zeta_max), param("t_max", p.fig4c_t_max), param("compression", p.compression)],
        tables: vec![long_table("fig4c_movements", "zeta", "movements", &all)],
        panels: vec![lines("Movements per passive wave", "damping ratio ζ", "movements", all)],
        claims: vec![claim],
    })
}
