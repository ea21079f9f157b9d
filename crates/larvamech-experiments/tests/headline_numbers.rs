//! The headline numbers, pinned by snapshots: every claim's verdict and key numbers at the
//! defaults (what `larvamech reproduce` writes into claims.json), and the numbers the README
//! quotes. A change in any of them fails here and is reviewed (`cargo insta review`).
//!
//! Numbers are written to four significant figures: the runs are deterministic on any machine
//! up to the last bits (FMA), so that is stable, and any real change shows.

use larvamech_experiments::{Claim, Figure, ReproduceParams, Reproduction, figure_ids};
use std::sync::atomic::AtomicBool;

/// Four significant figures; whole numbers (counts) as they are.
fn num(v: f64) -> String {
    if v.is_nan() {
        "none".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else if v == v.trunc() && v.abs() < 1e9 {
        format!("{}", v as i64)
    } else {
        format!("{v:.3e}")
    }
}

fn claims_text(figures: &[Figure]) -> String {
    let mut out = String::new();
    for fig in figures {
        for c in &fig.claims {
            out += &format!(
                "{} ({}): {}\n",
                c.id,
                fig.id,
                if c.holds { "holds" } else { "fails" }
            );
            for (name, v) in &c.values {
                out += &format!("  {name} = {}\n", num(*v));
            }
        }
    }
    out
}

fn claim<'a>(figures: &'a [Figure], id: &str) -> &'a Claim {
    figures
        .iter()
        .flat_map(|f| &f.claims)
        .find(|c| c.id == id)
        .unwrap_or_else(|| panic!("no claim {id}"))
}

fn value(figures: &[Figure], id: &str, name: &str) -> f64 {
    claim(figures, id)
        .value(name)
        .unwrap_or_else(|| panic!("claim {id} has no value {name}"))
}

/// The numbers the README quotes, in the README's own precision.
fn readme_text(figures: &[Figure]) -> String {
    let all: Vec<&Claim> = figures.iter().flat_map(|f| &f.claims).collect();
    let v = |id: &str, name: &str| value(figures, id, name);
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let orders: Vec<f64> = claim(figures, "euler_ledger_criterion")
        .values
        .iter()
        .filter(|(n, _)| n.starts_with("order_state_"))
        .map(|(_, o)| *o)
        .collect();
    let lo = orders.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = orders.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let exact_ledger = v("euler_ledger_criterion", "exact_ledger_fig4a")
        .max(v("euler_ledger_criterion", "exact_ledger_fig6"));
    [
        format!(
            "claims that hold: {} of {}",
            all.iter().filter(|c| c.holds).count(),
            all.len()
        ),
        format!(
            "claims that fail: {}",
            all.iter()
                .filter(|c| !c.holds)
                .map(|c| c.id.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        format!(
            "Fig. 7A root of ΔE: d = inf {:.5}, d = 0.1 {:.5}",
            v("zero_energy_gain", "root_d_inf"),
            v("zero_energy_gain", "root_d_sat")
        ),
        format!(
            "Fig. 7A largest ΔE at d = inf: {:.2e}",
            v(
                "delta_e_exponential_unsaturated_saturating_with_d",
                "largest_delta_e_d_inf"
            )
        ),
        format!(
            "Fig. 5B lowest-mode width: {:.4} without friction, {:.4} with, ratio {:.2}",
            v("friction_lowers_without_broadening", "width_frictionless"),
            v("friction_lowers_without_broadening", "width_friction"),
            v("friction_lowers_without_broadening", "width_ratio")
        ),
        format!(
            "Fig. 4A tail movements started while the head slides (γ_fb = 0.4): rigid link {}, ring {}",
            v("wave_reenters_only_with_link", "reentries_rigid_fb_0.4"),
            v("wave_reenters_only_with_link", "reentries_ring_fb_0.4")
        ),
        format!(
            "Fig. 7B cells with continuous locomotion: {} of 20",
            v("feedback_fails_with_high_friction", "continuous_cells")
        ),
        format!(
            "Euler at dt = 1e-3: ledger {} (Fig. 4A), {} (Fig. 6); movements {} for {}, {} for {}",
            pct(v("euler_ledger_criterion", "euler_ledger_fig4a")),
            pct(v("euler_ledger_criterion", "euler_ledger_fig6")),
            v("euler_ledger_criterion", "euler_movements_fig4a"),
            v("euler_ledger_criterion", "exact_movements_fig4a"),
            v("euler_ledger_criterion", "euler_movements_fig6"),
            v("euler_ledger_criterion", "exact_movements_fig6"),
        ),
        format!(
            "semi-implicit Euler at dt = 1e-3: ledger {:.3} %, {:.3} %",
            100.0 * v("euler_ledger_criterion", "symplectic_ledger_fig4a"),
            100.0 * v("euler_ledger_criterion", "symplectic_ledger_fig6")
        ),
        format!("observed orders of the final state: {lo:.2}–{hi:.2}"),
        format!(
            "exact ledger below 1e-12: {}",
            if exact_ledger < 1e-12 { "yes" } else { "no" }
        ),
    ]
    .into_iter()
    // Under how many of its readings each claim holds (the README's account of the claims).
    .chain(all.iter().map(|c| {
        format!(
            "{}: holds under {} of {} readings",
            c.id,
            c.readings.iter().filter(|r| r.holds).count(),
            c.readings.len()
        )
    }))
    .collect::<Vec<_>>()
    .join("\n")
        + "\n"
}

fn run_all(p: &ReproduceParams, ids: &[&str]) -> Vec<Figure> {
    // One reproduction, as `larvamech reproduce` runs them: figures share their common runs.
    let r = Reproduction::new();
    let cancel = AtomicBool::new(false);
    ids.iter()
        .map(|id| {
            r.run_figure(id, p, &cancel)
                .unwrap_or_else(|e| panic!("{id}: {e}"))
        })
        .collect()
}

#[test]
fn headline_numbers_at_the_defaults() {
    let figures = run_all(&ReproduceParams::default(), &figure_ids());
    insta::assert_snapshot!("claims_at_defaults", claims_text(&figures));
    insta::assert_snapshot!("readme_numbers", readme_text(&figures));
}
