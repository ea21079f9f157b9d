//! The shapes the paper reports, checked on reduced grids (not pixels).

use larvamech::{Model, ModelParams, normal_modes};
use larvamech_experiments::{Panel, ReproduceParams, Table, figure_ids, run_figure};

fn table<'a>(fig: &'a larvamech_experiments::Figure, name: &str) -> &'a Table {
    fig.tables
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("{} has no table {name}", fig.id))
}

/// Rows of a long table `(series, x, y)` for one series.
fn series_of(t: &Table, k: usize) -> (Vec<f64>, Vec<f64>) {
    let rows: Vec<&Vec<f64>> = t.rows.iter().filter(|r| r[0] == k as f64).collect();
    (
        rows.iter().map(|r| r[1]).collect(),
        rows.iter().map(|r| r[2]).collect(),
    )
}

#[test]
fn frictionless_resonance_peaks_sit_within_2_percent_of_the_normal_modes() {
    let p = ReproduceParams {
        fig5_omega_min: 0.4,
        fig5_omega_max: 2.1,
        fig5_points: 171,
        fig5_cycles: 40.0,
        fig5_dt: 1e-2,
        // The spring ring: every one of its modes is excited from the tail (with the rigid
        // link the fifth barely is: "four peaks are evident").
        link: larvamech::Topology::Ring,
        ..ReproduceParams::default()
    };
    let fig = run_figure("fig5a", &p).unwrap();
    let (omega, power) = series_of(table(&fig, "fig5a_power"), 0); // ζ = 0.005
    let top = power.iter().cloned().fold(0.0, f64::max);
    let peaks: Vec<f64> = (1..power.len() - 1)
        .filter(|&k| power[k] > power[k - 1] && power[k] >= power[k + 1] && power[k] > 0.02 * top)
        .map(|k| omega[k])
        .collect();
    // The modes of the body the figure drives: the ring.
    let mut params = ModelParams::default();
    params.body.topology = larvamech::Topology::Ring;
    let model = Model::new(params).unwrap();
    let modes: Vec<f64> = normal_modes(&model)
        .omega
        .into_iter()
        .filter(|&w| w > 0.0)
        .collect();
    assert!(peaks.len() >= 4, "peaks at {peaks:?}");
    for w in &peaks {
        let nearest = modes
            .iter()
            .map(|m| (w - m).abs() / m)
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest <= 0.02,
            "peak at {w} is {nearest:.3} from the nearest mode of {modes:?}"
        );
    }
    // Every distinct mode frequency in range has a peak.
    let mut distinct = modes.clone();
    distinct.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    for m in distinct.iter().filter(|&&m| m > 0.4 && m < 2.1) {
        assert!(
            peaks.iter().any(|w| (w - m).abs() / m <= 0.02),
            "no peak near mode {m}: {peaks:?}"
        );
    }
}

#[test]
fn movements_of_the_light_friction_wave_fall_as_damping_grows() {
    let p = ReproduceParams::reduced();
    let fig = run_figure("fig4c", &p).unwrap();
    let (zeta, movements) = series_of(table(&fig, "fig4c_movements"), 0); // (γ_ks, γ_fb) = (0.1, 0.4)
    assert_eq!(zeta.first(), Some(&0.0));
    assert_eq!(zeta.last(), Some(&2.0));
    let (first, last) = (movements[0], *movements.last().unwrap());
    assert!(
        first > last,
        "movements {movements:?} do not fall from ζ = 0 to ζ = 2"
    );
    // From ζ = 0.5 on, more damping never brings more movements.
    let from = zeta.iter().position(|&z| z >= 0.5).unwrap();
    for w in movements[from..].windows(2) {
        assert!(w[1] <= w[0], "{movements:?}");
    }
}

#[test]
fn unsaturated_energy_change_crosses_zero_once() {
    let p = ReproduceParams::reduced();
    let fig = run_figure("fig7a", &p).unwrap();
    let (beta, delta) = series_of(table(&fig, "fig7a_delta_e"), 0); // d = ∞
    let finite: Vec<(f64, f64)> = beta
        .iter()
        .zip(&delta)
        .filter(|(_, e)| e.is_finite())
        .map(|(b, e)| (*b, *e))
        .collect();
    let crossings = finite
        .windows(2)
        .filter(|w| (w[0].1 < 0.0) != (w[1].1 < 0.0))
        .count();
    assert_eq!(crossings, 1, "ΔE(β) = {finite:?}");
    assert!(
        finite[0].1 < 0.0,
        "without feedback the passive wave loses energy"
    );
    let roots = table(&fig, "fig7a_roots");
    let root = roots.rows[0][1];
    let bracket = finite
        .windows(2)
        .find(|w| (w[0].1 < 0.0) != (w[1].1 < 0.0))
        .unwrap();
    assert!(
        root >= bracket[0].0 && root <= bracket[1].0,
        "root {root} outside its bracket {bracket:?}"
    );
}

#[test]
fn every_figure_has_panels_tables_and_consistent_data() {
    let p = ReproduceParams::reduced();
    for id in [
        "fig3a",
        "fig3b",
        "fig3c",
        "fig4a",
        "fig4b",
        "fig6",
        "convergence",
    ] {
        let fig = run_figure(id, &p).unwrap();
        assert_eq!(fig.id, id);
        assert!(!fig.panels.is_empty() && !fig.tables.is_empty() && !fig.caption.is_empty());
        for t in &fig.tables {
            assert!(!t.rows.is_empty(), "{id}/{} is empty", t.name);
            assert!(
                t.rows.iter().all(|r| r.len() == t.columns.len()),
                "{id}/{} has ragged rows",
                t.name
            );
        }
        for panel in &fig.panels {
            if let Panel::Lines { series, .. } = panel {
                assert!(
                    series
                        .iter()
                        .all(|s| s.x.len() == s.y.len() && !s.x.is_empty())
                );
            }
        }
    }
    assert_eq!(figure_ids().len(), 15);
    assert!(matches!(
        run_figure("fig99", &p),
        Err(larvamech_experiments::Error::UnknownFigure { .. })
    ));
}

#[test]
fn the_single_segment_claims_hold() {
    let fig = run_figure("fig3a", &ReproduceParams::reduced()).unwrap();
    for claim in &fig.claims {
        assert!(claim.holds, "{}: {}", claim.id, claim.measured);
    }
}

#[test]
fn parameters_are_validated_and_listed() {
    let mut p = ReproduceParams::default();
    p.set("fig7_window", "60").unwrap();
    assert_eq!(p.fig7_window, 60.0);
    let err = p.set("fig7_window", "-1").unwrap_err().to_string();
    assert!(
        err.contains("fig7_window = -1 is not allowed: must be a number in (0, 1000000]"),
        "{err}"
    );
    let err = p.set("fig7_windw", "1").unwrap_err().to_string();
    assert!(err.contains("unknown parameter"), "{err}");
    let err = p.set("fig5_points", "many").unwrap_err().to_string();
    assert!(
        err.contains("must be a whole number in [2, 1000000]"),
        "{err}"
    );
    let names: Vec<&str> = p.entries().iter().map(|e| e.0).collect();
    assert!(names.contains(&"compression") && names.contains(&"fig7_tail_fraction"));
    assert!(
        p.entries().iter().all(|e| !e.2.is_empty()),
        "every parameter is documented"
    );
}

#[test]
fn fixed_step_schemes_converge_to_the_exact_solution_at_first_order() {
    // Reduced: dt from 1e-1 to 5e-5 over t ∈ [0, 20], orders fitted over dt ≤ 1e-3. There
    // semi-implicit Euler is first order; forward Euler at least first order (at dt = 1e-3 it
    // still miscounts the passive wave's movements, so its error falls faster than dt at first).
    // The default (rigid) link. Its feedback run takes the exact solution's stick–slip branch
    // only from dt = 5e-5 on (measured: at 1e-4 it makes 141 movements for 151 over t = 40),
    // so the study goes one step further down than the other reduced figures.
    let p = ReproduceParams {
        convergence_dt_min: 5e-5,
        ..ReproduceParams::reduced()
    };
    let fig = run_figure("convergence", &p).unwrap();
    let orders = table(&fig, "convergence_orders");
    assert_eq!(orders.rows.len(), 4);
    for row in &orders.rows {
        let (case, scheme, order) = (row[0], row[1], row[2]);
        let allowed = if scheme == 1.0 { 0.8..1.3 } else { 0.8..3.0 };
        assert!(
            allowed.contains(&order),
            "case {case} scheme {scheme}: observed order {order}"
        );
    }
    let errors = table(&fig, "convergence_errors");
    // At the smallest step every run counts the exact movements and the errors are small.
    let dt_min = errors
        .rows
        .iter()
        .map(|r| r[2])
        .fold(f64::INFINITY, f64::min);
    for r in errors.rows.iter().filter(|r| r[2] == dt_min) {
        assert!(r[3] < 0.05, "state error {} at dt {dt_min}", r[3]);
    }
    let exact = table(&fig, "convergence_exact");
    for r in &exact.rows {
        assert!(r[5] < 1e-12, "exact ledger {}", r[5]);
        assert!(r[1] > 10.0, "events {}", r[1]);
    }
    // The paper's 1 % test for forward Euler at dt = 1e-3 is reported as a claim.
    assert_eq!(fig.claims.len(), 1);
    assert_eq!(fig.claims[0].id, "euler_ledger_criterion");
}

#[test]
fn figures_run_with_the_exact_scheme_too() {
    // `--set scheme=exact`: the same figures from the exact solution; their claims still hold.
    let mut p = ReproduceParams::reduced();
    p.set("scheme", "exact").unwrap();
    for id in ["fig3a", "fig4a"] {
        let fig = run_figure(id, &p).unwrap();
        for claim in &fig.claims {
            assert!(claim.holds, "{id}: {} — {}", claim.id, claim.measured);
        }
    }
    assert!(
        p.entries()
            .iter()
            .any(|(name, value, _)| *name == "scheme" && value == "exact")
    );
    assert!(
        p.set("scheme", "rk4")
            .unwrap_err()
            .to_string()
            .contains("scheme")
    );
}
