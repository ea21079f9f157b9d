//! Fig. 6: locomotion under local positive feedback — displacements, energies and muscle
//! tensions of the reading's body under `u = clamp(-β ṡ, 0, d)`, and whether the same controller sustains
//! locomotion once head and tail are decoupled.

use super::fig4::link_velocity_gap;
use crate::common::{
    Ctx, FeedbackCase, continuous, energy_maps, feedback_run, friction, lines, long_table,
    offset_displacements, param, series,
};
use crate::{Claim, Error, Figure, GainChoice, Series, Table};
use larvamech::{RunResult, Termination, Topology, Trajectory};

/// The reading of Fig. 7A whose root is Fig. 6's tuned gain: Fig. 6's body and start (its
/// link, `d`, `γ_fb`, compression) over Fig. 7A's window.
pub(crate) fn fig6_tuning_reading(p: &crate::ReproduceParams) -> super::fig7c::EnergyReading {
    super::fig7c::EnergyReading {
        link: p.link,
        d: p.fig6_d,
        gamma_fb: p.gamma_fb,
        compression: p.compression,
        window: p.fig7_window,
    }
}

/// `E(T) − E(0)` of a finished run.
fn energy_change(r: &RunResult) -> f64 {
    r.energy.kinetic + r.energy.elastic - r.energy.initial
}

pub(crate) fn fig6(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let f = friction(p.gamma_fb, 0.1);
    let case = |beta: f64, topology: Topology| FeedbackCase {
        friction: f,
        zeta: 0.0,
        beta,
        d: p.fig6_d,
        topology,
    };
    let (_, _, tuned) = super::fig7c::energy_change_roots(
        ctx,
        &super::fig7c::RootSearch::of(p),
        &[fig6_tuning_reading(p)],
    )?;
    let tuned = tuned[0];
    let (res, tr) = feedback_run(ctx, case(p.fig6_beta, p.link), p.fig4_t_end, true)?;
    let tuned_run = match tuned {
        Some(b) => Some(feedback_run(ctx, case(b, p.link), p.fig4_t_end, true)?),
        None => None,
    };
    let disp = offset_displacements(&tr, "feedback", p.compression);
    let (energy_panels, energy_tables) = energy_maps(&tr, "fig6");
    let u_max = tr.u.iter().cloned().fold(0.0, f64::max).max(1e-300);
    let tensions: Vec<Series> = (0..tr.segments)
        .map(|j| {
            series(
                format!("segment {j}"),
                tr.t.clone(),
                (0..tr.len())
                    .map(|k| tr.u_at(k)[j] / u_max + j as f64)
                    .collect(),
            )
        })
        .collect();
    let sustains = |r: &RunResult, t: &Trajectory| {
        continuous(t, p.fig7_tail_fraction) && r.termination == Termination::Completed
    };
    // The claim at the gain the reading asks for: the paper's β or the tuned one.
    let claim_beta = match p.fig6_gain {
        GainChoice::Literal => Some(p.fig6_beta),
        GainChoice::Tuned => tuned,
    };
    let statement = "Local positive feedback sustains locomotion in the linked body and fails when head and tail are decoupled.";
    let claim = match claim_beta {
        Some(beta) => {
            let (linked_res, linked) = match &tuned_run {
                Some(run) if beta != p.fig6_beta => run,
                _ => &(res.clone(), tr.clone()),
            };
            let sustained = sustains(linked_res, linked);
            // The same controller with head and tail decoupled.
            let (open_res, open) =
                feedback_run(ctx, case(beta, Topology::Open), p.fig4_t_end, true)?;
            let open_sustained = continuous(&open, p.fig7_tail_fraction);
            Claim::new(
                "feedback_needs_head_tail_link",
                statement,
                format!(
                    "β = {beta:.4} ({}), d = {}, γ_fb = {}, head pushed back by {}: {} link {} (in the last {} every node slides and the centre of mass advances), centre of mass moved {:.3} in all; open chain {}, centre of mass moved {:.3}",
                    match p.fig6_gain {
                        GainChoice::Literal => "the paper's",
                        GainChoice::Tuned => "tuned: ΔE = 0 over Fig. 7A's window",
                    },
                    p.fig6_d,
                    p.gamma_fb,
                    p.compression,
                    p.link,
                    if sustained { "sustained" } else { "not sustained" },
                    p.fig7_tail_fraction,
                    linked_res.centre_of_mass_displacement,
                    if open_sustained { "sustained" } else { "not sustained" },
                    open_res.centre_of_mass_displacement
                ),
                p.link != Topology::Open && sustained && !open_sustained,
            )
            .with_value("beta", beta)
            .with_value("linked_sustained", f64::from(u8::from(sustained)))
            .with_value(
                "linked_com_displacement",
                linked_res.centre_of_mass_displacement,
            )
            .with_value("open_sustained", f64::from(u8::from(open_sustained)))
            .with_value("open_com_displacement", open_res.centre_of_mass_displacement)
        }
        None => Claim::new(
            "feedback_needs_head_tail_link",
            statement,
            format!(
                "no tuned gain: ΔE(β) has no upward zero on the grid for the {} link, d = {}, γ_fb = {}, head pushed back by {}, window {}",
                p.link, p.fig6_d, p.gamma_fb, p.compression, p.fig7_window
            ),
            false,
        )
        .with_value("beta", f64::NAN),
    };
    let literal_change = energy_change(&res);
    let tuned_text = match (&tuned, &tuned_run) {
        (Some(b), Some((r, _))) => format!(
            "At the tuned gain β = {b:.4} (the Fig. 7A root of this reading: ΔE = 0 over a window of {}) the total energy changes by {:+.3} over {} ({:.3} → {:.3}).",
            p.fig7_window,
            energy_change(r),
            p.fig4_t_end,
            r.energy.initial,
            r.energy.kinetic + r.energy.elastic
        ),
        _ => {
            "ΔE(β) has no upward zero on the grid for this reading: there is no tuned gain.".into()
        }
    };
    let mut tables = vec![
        long_table("fig6_displacements", "t", "x_plus_offset", &disp),
        long_table("fig6_tensions", "t", "u_normalised_plus_offset", &tensions),
    ];
    tables.extend(energy_tables);
    let mut panels = vec![lines(
        &format!(
            "Displacements at the paper's β = {} (offset by index)",
            p.fig6_beta
        ),
        "time (t_c)",
        "x_i + offset",
        disp,
    )];
    panels.extend(energy_panels);
    panels.push(lines(
        "Muscle tensions (normalised, offset)",
        "time (t_c)",
        "u_j / max u + j",
        tensions,
    ));
    let mut summary = vec![vec![
        p.fig6_beta,
        literal_change,
        res.centre_of_mass_displacement,
        f64::from(u8::from(sustains(&res, &tr))),
        link_velocity_gap(&tr),
    ]];
    if let (Some(b), Some((r, t))) = (tuned, &tuned_run) {
        let d = offset_displacements(t, "tuned", p.compression);
        tables.push(long_table(
            "fig6_tuned_displacements",
            "t",
            "x_plus_offset",
            &d,
        ));
        panels.push(lines(
            &format!("Displacements at the tuned β = {b:.4} (offset by index)"),
            "time (t_c)",
            "x_i + offset",
            d,
        ));
        summary.push(vec![
            b,
            energy_change(r),
            r.centre_of_mass_displacement,
            f64::from(u8::from(sustains(r, t))),
            link_velocity_gap(t),
        ]);
    }
    tables.push(Table {
        name: "fig6_runs".into(),
        columns: [
            "beta",
            "delta_e",
            "com_displacement",
            "sustained",
            "max_tail_head_velocity_gap",
        ]
        .map(String::from)
        .to_vec(),
        rows: summary,
        text: vec![],
    });
    Ok(Figure {
        id: "fig6".into(),
        title: "Locomotion under local positive feedback".into(),
        caption: format!(
            "Displacements, energies per segment and node, and normalised muscle tensions under u = clamp(-β ṡ, 0, d) with the paper's β = {}, d = {}, other parameters as in Fig. 4A ({} link, γ_fb = {}, head pushed back by {}): the total energy changes by {:+.3} over {} ({:.3} → {:.3}), not the paper's \"near-constant total body energy\". {tuned_text}",
            p.fig6_beta,
            p.fig6_d,
            p.link,
            p.gamma_fb,
            p.compression,
            literal_change,
            p.fig4_t_end,
            res.energy.initial,
            res.energy.kinetic + res.energy.elastic
        ),
        comparison: "The paper does not state d for Fig. 6; d is a parameter here. The paper tuned β for near-constant energy (Fig. 7A); its β = 0.105 is that tuning under its own unstated start and window, so both runs are shown.".into(),
        parameters: vec![
            param("beta", p.fig6_beta),
            param("tuned beta", tuned.map_or("none".into(), |b| format!("{b:.5}"))),
            param("claim gain", p.fig6_gain),
            param("d", p.fig6_d),
            param("link", p.link),
            param("gamma_fb", p.gamma_fb),
            param("compression", p.compression),
            param("t_end", p.fig4_t_end),
        ],
        tables,
        panels,
        claims: vec![claim],
    })
}
