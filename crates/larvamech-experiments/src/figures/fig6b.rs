//! Fig. 6B (ours): the smallest feedback gain that sustains locomotion, by head–tail link and
//! start compression — the paper's "if the head and tail are decoupled, positive feedback fails"
//! under every reading of the link (docs/model.md §1, §6).

use crate::common::{Ctx, body, friction, head_compressed, param};
use crate::readings::{Job, LINKS, cell, grid_scheme, link_muscle, step_grid, sustained_runs};
use crate::{Claim, Error, Figure, Panel, ReproduceParams, Table};
use larvamech::{ModelParams, Topology};

/// The Fig. 6B body: positive feedback at `beta` from the head pushed back by `c`.
pub(crate) fn fig6b_job(p: &ReproduceParams, link: Topology, c: f64, beta: f64) -> Job {
    Job::new(
        ModelParams {
            body: body(11, link, vec![]),
            friction: friction(p.gamma_fb, 0.1),
            zeta: 0.0,
            muscle_limit: p.fig6_d,
            ..ModelParams::default()
        },
        Some(beta),
        head_compressed(11, c),
        vec![0.0; 11],
    )
}

/// Whether each (link, compression, gain) of the grid sustains locomotion, link slowest.
pub(crate) fn sustain_grid(
    ctx: &Ctx<'_>,
    links: &[Topology],
    compressions: &[f64],
    betas: &[f64],
) -> Result<Vec<bool>, Error> {
    let p = ctx.p;
    let mut jobs = Vec::new();
    for &link in links {
        for &c in compressions {
            for &beta in betas {
                jobs.push(fig6b_job(p, link, c, beta));
            }
        }
    }
    Ok(sustained_runs(
        ctx,
        &jobs,
        grid_scheme(p.scheme),
        p.dt,
        p.fig6b_t_end,
        p.fig7_tail_fraction,
        p.fig6b_sample,
        p.fig6b_min_advance,
    )?
    .into_iter()
    .map(|(ok, _)| ok)
    .collect())
}

/// The smallest gain of each (link, compression) that sustains locomotion, link slowest.
pub(crate) fn thresholds(
    ctx: &Ctx<'_>,
    links: &[Topology],
    compressions: &[f64],
) -> Result<Vec<Option<f64>>, Error> {
    let p = ctx.p;
    let betas = step_grid(p.fig6b_beta_step, p.fig6b_beta_max);
    let ok = sustain_grid(ctx, links, compressions, &betas)?;
    Ok(ok
        .chunks(betas.len())
        .map(|row| row.iter().position(|&s| s).map(|k| betas[k]))
        .collect())
}

pub(crate) fn fig6b(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let cs = &p.fig6b_compressions.0;
    let found = thresholds(ctx, &LINKS, cs)?;
    let mut rows = Vec::new();
    let mut names = Vec::new();
    let mut beta_text = Vec::new();
    for (k, link) in LINKS.iter().enumerate() {
        for (j, &c) in cs.iter().enumerate() {
            let b = found[k * cs.len() + j];
            rows.push(vec![
                f64::NAN,
                f64::from(u8::from(link_muscle(*link))),
                c,
                b.unwrap_or(f64::NAN),
            ]);
            names.push(link.name().to_string());
            beta_text.push(cell(b));
        }
    }
    let values: Vec<Vec<f64>> = found
        .chunks(cs.len())
        .map(|r| r.iter().map(|b| b.unwrap_or(f64::NAN)).collect())
        .collect();
    let text = |k: usize| {
        cs.iter()
            .enumerate()
            .map(|(j, c)| {
                format!(
                    "c = {c}: {}",
                    found[k * cs.len() + j].map_or("none".into(), |b| format!("{b}"))
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    Ok(Figure {
        id: "fig6b".into(),
        title: "Smallest feedback gain that sustains locomotion, by head–tail link".into(),
        caption: format!(
            "The smallest β on a {} grid over [0, {}] at which positive feedback (d = {}, γ = 0.9, γ_fb = {}, γ_ks = 0.1, ζ = 0) sustains locomotion from the head pushed back by c: over {} time units, every node slides at some sample (every {}) of the last {} and the centre of mass advances more than {} over it. Black: no gain on the grid sustains it.",
            p.fig6b_beta_step,
            p.fig6b_beta_max,
            p.fig6_d,
            p.gamma_fb,
            p.fig6b_t_end,
            p.fig6b_sample,
            p.fig7_tail_fraction,
            p.fig6b_min_advance
        ),
        comparison: format!(
            "The paper: with head and tail decoupled, feedback fails. Smallest sustaining gains — {}.",
            LINKS
                .iter()
                .enumerate()
                .map(|(k, l)| format!("{}: {}", l.name(), text(k)))
                .collect::<Vec<_>>()
                .join("; ")
        ),
        parameters: vec![
            param("links", LINKS.map(|t| t.name()).join(", ")),
            param("compression", &p.fig6b_compressions),
            param(
                "beta grid",
                format!("0 to {} step {}", p.fig6b_beta_max, p.fig6b_beta_step),
            ),
            param("d", p.fig6_d),
            param("gamma_fb", p.gamma_fb),
            param("t_end", p.fig6b_t_end),
            param("sample interval", p.fig6b_sample),
            param("tail fraction", p.fig7_tail_fraction),
            param("min advance", p.fig6b_min_advance),
        ],
        panels: vec![Panel::Heatmap {
            title: "Smallest sustaining β".into(),
            x_label: "start compression c".into(),
            y_label: "head–tail link".into(),
            x: (0..cs.len()).map(|k| k as f64).collect(),
            columns: cs.iter().map(|c| c.to_string()).collect(),
            rows: LINKS.iter().map(|l| l.name().to_string()).collect(),
            values,
            value_label: "β_min".into(),
        }],
        tables: vec![Table {
            name: "fig6b_thresholds".into(),
            columns: ["topology", "link_muscle", "compression", "beta_min"]
                .map(String::from)
                .to_vec(),
            rows,
            text: vec![(0, names), (3, beta_text)],
        }],
        claims: Vec::<Claim>::new(),
    })
}
