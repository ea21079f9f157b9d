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

/// Fig. 4A's runs: the reading's link and `γ_fb` first, then the other links (the passive
/// `ring-passive-link` is the ring) and the other of the caption's and the text's `γ_fb`.
fn fig4a_runs(p: &crate::ReproduceParams) -> Vec<(Topology, f64)> {
    let mut runs = vec![(p.link, p.gamma_fb)];
    for link in [Topology::Rigid, Topology::Ring, Topology::Open] {
        if link != p.link && !(link == Topology::Ring && p.link == Topology::RingPassiveLink) {
            runs.push((link, p.gamma_fb));
        }
    }
    let other = if p.gamma_fb == 0.9 { 0.4 } else { 0.9 };
    runs.push((p.link, other));
    runs
}

/// The largest `|ẋ_tail − ẋ_head|` at any sample (0 for the rigid link, by the constraint).
pub(crate) fn link_velocity_gap(tr: &Trajectory) -> f64 {
    (0..tr.len())
        .map(|k| (tr.v_at(k)[0] - tr.v_at(k)[tr.nodes - 1]).abs())
        .fold(0.0, f64::max)
}

pub(crate) fn fig4a(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let runs = fig4a_runs(p);
    let results: Vec<(RunResult, Trajectory)> = runs
        .par_iter()
        .map(|&(t, fb)| passive_wave(ctx, t, friction(fb, 0.1), 0.0, p.fig4_t_end))
        .collect::<Result<_, Error>>()?;
    let mut panels = Vec::new();
    let mut tables = Vec::new();
    let mut summary_rows = Vec::new();
    for (k, ((link, fb), (res, tr))) in runs.iter().zip(&results).enumerate() {
        let label = format!("{link}, γ_fb = {fb}");
        let s = offset_displacements(tr, &label, p.compression);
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
            f64::NAN,
            *fb,
            res.movements() as f64,
            res.centre_of_mass_displacement,
            tail_starts_during_head_motion(tr) as f64,
            link_velocity_gap(tr),
        ]);
    }
    tables.push(Table {
        name: "fig4a_runs".into(),
        columns: vec![
            "run".into(),
            "topology".into(),
            "gamma_fb".into(),
            "movements".into(),
            "com_displacement".into(),
            "tail_starts_during_head_motion".into(),
            "max_tail_head_velocity_gap".into(),
        ],
        rows: summary_rows,
        text: vec![(1, runs.iter().map(|(l, _)| l.name().to_string()).collect())],
    });
    let first_moves = |tr: &Trajectory| -> Vec<f64> {
        (0..tr.nodes)
            .map(|i| episode_starts(tr, i).first().copied().unwrap_or(f64::NAN))
            .collect()
    };
    let reading = first_moves(&results[0].1);
    let open_run = runs
        .iter()
        .position(|r| r.0 == Topology::Open)
        .expect("the open chain is always run");
    let open = first_moves(&results[open_run].1);
    // From the tail to the middle (in the spring ring a second wave leaves the junction
    // head-to-tail and meets this one mid-body).
    let tail_to_head = reading.windows(2).take(4).all(|w| w[0] < w[1]);
    let reentry: Vec<usize> = results
        .iter()
        .map(|(_, tr)| tail_starts_during_head_motion(tr))
        .collect();
    let open_tail_last = open[0].is_finite() && open[1..].iter().all(|&t| t < open[0]);
    let linked = p.link != Topology::Open;
    let claim = Claim::new(
        "wave_reenters_only_with_link",
        "Passive waves travel tail-to-head, and re-enter at the tail only when head and tail are linked.",
        format!(
            "{} (γ_fb = {}, head pushed back by {}): first movements of nodes 0–5 at t = {} ({}). Tail movements that start while the head slides: {}. In the open chain the tail first moves at t = {:.2}{}.",
            p.link,
            p.gamma_fb,
            p.compression,
            fmt_list(
                &reading[..6]
                    .iter()
                    .map(|t| (t * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            ),
            if tail_to_head {
                "increasing from the tail"
            } else {
                "not increasing from the tail"
            },
            runs.iter()
                .zip(&reentry)
                .map(|((l, fb), n)| format!("{l} (γ_fb = {fb}) {n}"))
                .collect::<Vec<_>>()
                .join(", "),
            open[0],
            if open_tail_last {
                ", after every other node (reached only through the body)"
            } else {
                ""
            }
        ),
        linked && tail_to_head && reentry[0] >= 1 && reentry[open_run] == 0 && open_tail_last,
    );
    // Key numbers by run (`<link>_fb_<γ_fb>`), the reading's run first.
    let claim = runs
        .iter()
        .zip(&reentry)
        .fold(claim, |c, ((l, fb), n)| {
            c.with_value(format!("reentries_{}_fb_{fb}", l.name()), *n as f64)
        })
        .with_value("open_tail_first_move", open[0]);
    let claim = runs
        .iter()
        .zip(&results)
        .fold(claim, |c, ((l, fb), (r, _))| {
            c.with_value(
                format!("movements_{}_fb_{fb}", l.name()),
                r.movements() as f64,
            )
        });
    Ok(Figure {
        id: "fig4a".into(),
        title: "Passive peristaltic waves of the whole body".into(),
        caption: format!(
            "Segment-boundary displacements without muscle tension, ζ = 0, γ = 0.9, γ_ks = 0.1, the head pushed back by {} at rest: the {} link with γ_fb = {} (the reading), the other links, and the other of the caption's γ_fb = 0.9 and the text's 0.4.",
            p.compression, p.link, p.gamma_fb
        ),
        comparison: "With the rigid link only the head segment is strained at the start; the head expands forward, the link carries the tail with it and compresses the tail segment, and one wave runs tail to head. In the spring ring Σ s_j = 0, so compressing the head segment also stretches the link, and waves leave the junction both ways. Without a link the tail is reached only by the wave running down the body.".into(),
        parameters: vec![param("link", p.link), param("gamma_fb", p.gamma_fb), param("compression", p.compression), param("zeta", 0), param("t_end", p.fig4_t_end), param("dt", p.dt)],
        panels,
        tables,
        claims: vec![claim],
    })
}

pub(crate) fn fig4b(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let (_, tr) = passive_wave(ctx, p.link, friction(p.gamma_fb, 0.1), 0.0, p.fig4_t_end)?;
    let (panels, tables) = energy_maps(&tr, "fig4b");
    Ok(Figure {
        id: "fig4b".into(),
        title: "Elastic energy per segment and kinetic energy per node during the passive wave".into(),
        caption: format!("Elastic energy stored in each segment (top) and kinetic energy of each segment boundary (bottom) during the wave of Fig. 4A ({} link, γ_fb = {}).", p.link, p.gamma_fb),
        comparison: "Energy moves from segment to segment as the wave passes; the head segment (9) starts loaded, and in the spring ring the head–tail link (segment 10) too.".into(),
        parameters: vec![param("link", p.link), param("compression", p.compression), param("gamma_fb", p.gamma_fb), param("t_end", p.fig4_t_end)],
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
            body: body(11, p.link, vec![]),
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
        parameters: vec![param("link", p.link), param("zeta step", p.fig4c_zeta_step), param("zeta max", p.fig4c_zeta_max), param("t_max", p.fig4c_t_max), param("compression", p.compression)],
        tables: vec![long_table("fig4c_movements", "zeta", "movements", &all)],
        panels: vec![lines("Movements per passive wave", "damping ratio ζ", "movements", all)],
        claims: vec![claim],
    })
}
