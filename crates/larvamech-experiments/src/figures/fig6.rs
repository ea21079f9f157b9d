//! Fig. 6: locomotion under local positive feedback — displacements, energies and muscle
//! tensions of the ring under `u = clamp(-β ṡ, 0, d)`, and whether the same controller sustains
//! locomotion once head and tail are decoupled.

use crate::common::{
    Ctx, FeedbackCase, continuous, energy_maps, feedback_run, friction, lines, long_table,
    offset_displacements, param, series,
};
use crate::{Claim, Error, Figure, Series};
use larvamech::{Termination, Topology};

pub(crate) fn fig6(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let f = friction(p.fig6_gamma_fb, 0.1);
    let (res, tr) = feedback_run(
        ctx,
        FeedbackCase {
            friction: f,
            zeta: 0.0,
            beta: p.fig6_beta,
            d: p.fig6_d,
            topology: Topology::Ring,
        },
        p.fig4_t_end,
        true,
    )?;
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
    let sustained =
        continuous(&tr, p.fig7_tail_fraction) && res.termination == Termination::Completed;
    // The same controller with head and tail decoupled.
    let (open_res, open) = feedback_run(
        ctx,
        FeedbackCase {
            friction: f,
            zeta: 0.0,
            beta: p.fig6_beta,
            d: p.fig6_d,
            topology: Topology::Open,
        },
        p.fig4_t_end,
        true,
    )?;
    let open_sustained = continuous(&open, p.fig7_tail_fraction);
    let claim = Claim::new(
        "feedback_needs_head_tail_link",
        "Local positive feedback sustains locomotion in the linked body and fails when head and tail are decoupled.",
        format!(
            "β = {}, d = {}, γ_fb = {}: ring {} (in the last quarter every node slides and the centre of mass advances), centre of mass moved {:.3} in all; open chain {}, centre of mass moved {:.3}",
            p.fig6_beta,
            p.fig6_d,
            p.fig6_gamma_fb,
            if sustained { "sustained" } else { "not sustained" },
            res.centre_of_mass_displacement,
            if open_sustained { "sustained" } else { "not sustained" },
            open_res.centre_of_mass_displacement
        ),
        sustained && !open_sustained,
    )
    .with_value("ring_sustained", f64::from(u8::from(sustained)))
    .with_value("ring_com_displacement", res.centre_of_mass_displacement)
    .with_value("open_sustained", f64::from(u8::from(open_sustained)))
    .with_value("open_com_displacement", open_res.centre_of_mass_displacement);
    Ok(Figure {
        id: "fig6".into(),
        title: "Locomotion under local positive feedback".into(),
        caption: format!(
            "Displacements, energies per segment and node, and normalised muscle tensions under u = clamp(-β ṡ, 0, d) with β = {}, d = {}, other parameters as in Fig. 4A.",
            p.fig6_beta, p.fig6_d
        ),
        comparison: "The paper does not state d for Fig. 6; d is a parameter here.".into(),
        parameters: vec![
            param("beta", p.fig6_beta),
            param("d", p.fig6_d),
            param("compression", p.compression),
            param("t_end", p.fig4_t_end),
        ],
        tables: [
            vec![
                long_table("fig6_displacements", "t", "x_plus_offset", &disp),
                long_table("fig6_tensions", "t", "u_normalised_plus_offset", &tensions),
            ],
            energy_tables,
        ]
        .concat(),
        panels: [
            vec![lines(
                "Displacements (offset by index)",
                "time (t_c)",
                "x_i + offset",
                disp,
            )],
            energy_panels,
            vec![lines(
                "Muscle tensions (normalised, offset)",
                "time (t_c)",
                "u_j / max u + j",
                tensions,
            )],
        ]
        .concat(),
        claims: vec![claim],
    })
}
