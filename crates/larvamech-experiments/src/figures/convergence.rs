//! The convergence study: how far the fixed-step schemes of docs/model.md §4 (forward Euler, the
//! paper's, and semi-implicit Euler) are from the exact event-driven solution, for the paper's
//! Fig. 4A and Fig. 6 cases, as the time step shrinks — and whether the paper's acceptance test
//! (ledger balanced within 1 % at `dt = 10⁻³` with forward Euler) holds for its own figures.

use crate::common::{Ctx, body, fmt_list, friction, head_compressed, param, run_one, series};
use crate::{Claim, Error, Figure, Panel, Series, Table};
use larvamech::{
    Controller, Model, ModelParams, NoRecord, Passive, PositiveFeedback, RunResult, RunSettings,
    Scheme, State,
};
use rayon::prelude::*;

/// Ledger errors below this are rounding, not truncation.
const ROUNDING_FLOOR: f64 = 1e-12;

/// One case of the study.
struct Case {
    label: String,
    params: ModelParams,
    /// Feedback gain, or `None` for the passive body.
    beta: Option<f64>,
}

/// Time steps 1, 2, 5 per decade from `max` down to `min` (both kept if they are of that form),
/// so that every step divides a whole-numbered duration.
fn one_two_five(max: f64, min: f64) -> Vec<f64> {
    let mut dts = Vec::new();
    let top = max.log10().ceil() as i32;
    let bottom = min.log10().floor() as i32 - 1;
    for e in (bottom..=top).rev() {
        for m in [5.0, 2.0, 1.0] {
            // Parse the decimal text so that 1e-3 is the double nearest to 0.001.
            let dt: f64 = format!("{m}e{e}").parse().expect("a decimal number");
            if dt <= max * (1.0 + 1e-12) && dt >= min * (1.0 - 1e-12) {
                dts.push(dt);
            }
        }
    }
    dts
}

/// The Theil–Sen slope of `log y` against `log x`: the median of the slopes between every pair
/// of points. A fixed-step run whose stick–slip events differ from the exact solution's by one
/// late stop lands on another branch, with an error of order one that is no discretisation
/// error; the median of pairwise slopes is not dragged by such a point (a least-squares fit is:
/// it once turned first order into an apparent 2.96).
fn slope(points: &[(f64, f64)]) -> f64 {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let mut slopes: Vec<f64> = Vec::new();
    for (i, a) in logs.iter().enumerate() {
        for b in &logs[i + 1..] {
            if a.0 != b.0 {
                slopes.push((b.1 - a.1) / (b.0 - a.0));
            }
        }
    }
    if slopes.is_empty() {
        return f64::NAN;
    }
    slopes.sort_by(f64::total_cmp);
    let m = slopes.len();
    if m % 2 == 1 {
        slopes[m / 2]
    } else {
        0.5 * (slopes[m / 2 - 1] + slopes[m / 2])
    }
}

fn simulate(ctx: &Ctx<'_>, case: &Case, scheme: Scheme, dt: f64) -> Result<RunResult, Error> {
    let p = ctx.p;
    let model = Model::new(case.params.clone())?;
    let initial = State::new(&model, head_compressed(11, p.compression), vec![0.0; 11])?;
    let feedback;
    let controller: &dyn Controller = match case.beta {
        Some(beta) => {
            feedback = PositiveFeedback::new(beta)?;
            &feedback
        }
        None => &Passive,
    };
    let settings = RunSettings {
        scheme,
        dt,
        t_end: p.convergence_t_end,
        stop_at_rest: false,
        ..RunSettings::default()
    };
    // Only the final state is compared: one sample at the start and one at the end.
    let settings = RunSettings {
        record_every: settings.steps().max(1),
        ..settings
    };
    run_one(ctx, &model, controller, initial, settings, &mut NoRecord)
}

/// Largest difference in any displacement or velocity.
fn state_error(a: &RunResult, b: &RunResult) -> f64 {
    a.state
        .x
        .iter()
        .zip(&b.state.x)
        .chain(a.state.v.iter().zip(&b.state.v))
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

struct Row {
    case: usize,
    scheme: Scheme,
    dt: f64,
    state_error: f64,
    com_error: f64,
    movements: u64,
    balance_error: f64,
}

pub(crate) fn convergence(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let cases = [
        Case {
            label: format!("Fig. 4A (passive, {} link, γ_fb = {})", p.link, p.gamma_fb),
            params: ModelParams {
                body: body(11, p.link, vec![]),
                friction: friction(p.gamma_fb, 0.1),
                ..ModelParams::default()
            },
            beta: None,
        },
        Case {
            label: format!(
                "Fig. 6 (feedback β = {}, d = {}, {} link, γ_fb = {})",
                p.fig6_beta, p.fig6_d, p.link, p.gamma_fb
            ),
            params: ModelParams {
                body: body(11, p.link, vec![]),
                friction: friction(p.gamma_fb, 0.1),
                muscle_limit: p.fig6_d,
                ..ModelParams::default()
            },
            beta: Some(p.fig6_beta),
        },
    ];
    let dts = one_two_five(p.convergence_dt_max, p.convergence_dt_min);
    let exact: Vec<RunResult> = cases
        .par_iter()
        .map(|c| simulate(ctx, c, Scheme::Exact, 1e-3))
        .collect::<Result<_, Error>>()?;
    let mut jobs: Vec<(usize, Scheme, f64)> = Vec::new();
    for c in 0..cases.len() {
        for s in Scheme::FIXED_STEP {
            jobs.extend(dts.iter().map(|&dt| (c, s, dt)));
        }
    }
    let rows: Vec<Row> = jobs
        .par_iter()
        .map(|&(case, scheme, dt)| {
            let r = simulate(ctx, &cases[case], scheme, dt)?;
            Ok(Row {
                case,
                scheme,
                dt,
                state_error: state_error(&r, &exact[case]),
                com_error: (r.centre_of_mass_displacement
                    - exact[case].centre_of_mass_displacement)
                    .abs(),
                movements: r.movements(),
                balance_error: p.ledger_norm.error(&r.energy),
            })
        })
        .collect::<Result<_, Error>>()?;

    let scheme_index = |s: Scheme| if s == Scheme::Euler { 0.0 } else { 1.0 };
    let select = |case: usize, scheme: Scheme| {
        rows.iter()
            .filter(move |r| r.case == case && r.scheme == scheme)
    };
    let label = |case: usize, scheme: Scheme| format!("{}, {scheme}", cases[case].label);
    // The asymptotic range.
    let fit_max = p.convergence_fit_dt_max * (1.0 + 1e-9);
    let mut orders = Vec::new();
    let (mut state_lines, mut balance_lines, mut movement_lines) =
        (Vec::new(), Vec::new(), Vec::new());
    for case in 0..cases.len() {
        for scheme in Scheme::FIXED_STEP {
            let rs: Vec<&Row> = select(case, scheme).collect();
            // The asymptotic range: small steps at which the run makes the exact solution's
            // movements (the same stick–slip events, counted).
            let exact_movements = exact[case].movements();
            let fit: Vec<&&Row> = rs
                .iter()
                .filter(|r| r.dt <= fit_max && r.movements == exact_movements)
                .collect();
            // Too few small steps on the exact branch (a reduced study): every step on it.
            let fit = if fit.len() >= 2 {
                fit
            } else {
                rs.iter()
                    .filter(|r| r.movements == exact_movements)
                    .collect()
            };
            let order_state = slope(
                &fit.iter()
                    .map(|r| (r.dt, r.state_error))
                    .collect::<Vec<_>>(),
            );
            // A ledger balanced to rounding (semi-implicit Euler once the passive body is at
            // rest) has no order: fit only errors above the rounding floor.
            let order_balance = slope(
                &fit.iter()
                    .filter(|r| r.balance_error > ROUNDING_FLOOR)
                    .map(|r| (r.dt, r.balance_error))
                    .collect::<Vec<_>>(),
            );
            orders.push((case, scheme, order_state, order_balance));
            let x: Vec<f64> = rs.iter().map(|r| r.dt).collect();
            state_lines.push(series(
                format!("{} (order {order_state:.2})", label(case, scheme)),
                x.clone(),
                rs.iter().map(|r| r.state_error).collect(),
            ));
            let order_text = if order_balance.is_nan() {
                "balanced to rounding".to_string()
            } else {
                format!("order {order_balance:.2}")
            };
            balance_lines.push(series(
                format!("{} ({order_text})", label(case, scheme)),
                x.clone(),
                rs.iter().map(|r| r.balance_error).collect(),
            ));
            movement_lines.push(series(
                label(case, scheme),
                x,
                rs.iter()
                    .map(|r| r.movements.abs_diff(exact[case].movements()) as f64)
                    .collect(),
            ));
        }
    }
    let (lo, hi) = (dts[dts.len() - 1], dts[0]);
    // A first-order guide through the smallest error at the largest step of the fit range.
    if let Some(anchor) = rows.iter().filter(|r| r.dt <= fit_max).max_by(|a, b| {
        a.dt.total_cmp(&b.dt)
            .then(b.state_error.total_cmp(&a.state_error))
    }) {
        let c = anchor.state_error / anchor.dt;
        state_lines.push(series(
            "first order (slope 1)",
            vec![lo, hi],
            vec![c * lo, c * hi],
        ));
    }
    balance_lines.push(series(
        "1 % (the paper's acceptance test)",
        vec![lo, hi],
        vec![0.01, 0.01],
    ));
    let exact_worst = exact
        .iter()
        .map(|r| p.ledger_norm.error(&r.energy))
        .fold(1e-17, f64::max);
    balance_lines.push(series(
        "exact (both cases, the larger)",
        vec![lo, hi],
        vec![exact_worst; 2],
    ));
    let log_log = |title: &str, y_label: &str, series: Vec<Series>, log_y: bool| Panel::Lines {
        title: title.into(),
        x_label: "time step dt".into(),
        y_label: y_label.into(),
        series,
        x_bands: vec![],
        x_marks: vec![],
        log_y,
        log_x: true,
    };
    let panels = vec![
        log_log(
            &format!(
                "Final-state error at t = {} against the exact solution",
                p.convergence_t_end
            ),
            "max |Δx|, |Δv|",
            state_lines,
            true,
        ),
        log_log(
            "Energy ledger balance error",
            "relative balance error",
            balance_lines,
            true,
        ),
        log_log(
            "Movement count against the exact solution",
            "|movements - exact movements|",
            movement_lines,
            false,
        ),
    ];

    // The paper's acceptance test, at its own step (or the grid's step nearest to it).
    let near = dts
        .iter()
        .copied()
        .min_by(|a, b| {
            (a.ln() - 1e-3f64.ln())
                .abs()
                .total_cmp(&(b.ln() - 1e-3f64.ln()).abs())
        })
        .expect("at least one step");
    let at = |case: usize, scheme: Scheme| {
        rows.iter()
            .find(|r| r.case == case && r.scheme == scheme && r.dt == near)
            .expect("every step ran")
    };
    let pct = |v: f64| format!("{:.3} %", 100.0 * v);
    let euler_ok = (0..cases.len()).all(|c| at(c, Scheme::Euler).balance_error < 0.01);
    let claim = Claim::new(
        "euler_ledger_criterion",
        "The paper accepted forward Euler at dt = 1e-3 because the energy ledger then balanced to within 1 %.",
        format!(
            "ledger errors divided by {}; forward Euler at dt = {near}: ledger error {} ({}), {} ({}); final-state error against the exact solution {:.3e} and {:.3e}, movements {} and {} (exact {} and {}). Semi-implicit Euler at the same step: ledger {} and {}, state error {:.3e} and {:.3e}. The exact scheme balances to {:.1e} and {:.1e}.",
            match p.ledger_norm {
                crate::LedgerNorm::E0PlusWork => "K0 + U0 + |muscle work| + |drive work|",
                crate::LedgerNorm::E0 => "K0 + U0",
            },
            pct(at(0, Scheme::Euler).balance_error),
            cases[0].label,
            pct(at(1, Scheme::Euler).balance_error),
            cases[1].label,
            at(0, Scheme::Euler).state_error,
            at(1, Scheme::Euler).state_error,
            at(0, Scheme::Euler).movements,
            at(1, Scheme::Euler).movements,
            exact[0].movements(),
            exact[1].movements(),
            pct(at(0, Scheme::Symplectic).balance_error),
            pct(at(1, Scheme::Symplectic).balance_error),
            at(0, Scheme::Symplectic).state_error,
            at(1, Scheme::Symplectic).state_error,
            p.ledger_norm.error(&exact[0].energy),
            p.ledger_norm.error(&exact[1].energy),
        ),
        euler_ok,
    )
    .with_value("dt", near)
    .with_value("euler_ledger_fig4a", at(0, Scheme::Euler).balance_error)
    .with_value("euler_ledger_fig6", at(1, Scheme::Euler).balance_error)
    .with_value("euler_movements_fig4a", at(0, Scheme::Euler).movements as f64)
    .with_value("euler_movements_fig6", at(1, Scheme::Euler).movements as f64)
    .with_value("exact_movements_fig4a", exact[0].movements() as f64)
    .with_value("exact_movements_fig6", exact[1].movements() as f64)
    .with_value("symplectic_ledger_fig4a", at(0, Scheme::Symplectic).balance_error)
    .with_value("symplectic_ledger_fig6", at(1, Scheme::Symplectic).balance_error)
    .with_value("exact_ledger_fig4a", p.ledger_norm.error(&exact[0].energy))
    .with_value("exact_ledger_fig6", p.ledger_norm.error(&exact[1].energy));
    let claim = orders.iter().fold(claim, |c, (case, s, o, b)| {
        let case = if *case == 0 { "fig4a" } else { "fig6" };
        c.with_value(format!("order_state_{case}_{s}"), *o)
            .with_value(format!("order_ledger_{case}_{s}"), *b)
    });

    let order_text = orders
        .iter()
        .map(|(c, s, o, b)| {
            let ledger = if b.is_nan() {
                "balanced to rounding".to_string()
            } else {
                format!("{b:.2}")
            };
            let case = if *c == 0 { "Fig. 4A" } else { "Fig. 6" };
            format!("{case} {s}: state {o:.2}, ledger {ledger}")
        })
        .collect::<Vec<_>>()
        .join("; ");
    let mut table_rows = Vec::new();
    for r in &rows {
        table_rows.push(vec![
            r.case as f64,
            scheme_index(r.scheme),
            r.dt,
            r.state_error,
            r.com_error,
            r.movements as f64,
            exact[r.case].movements() as f64,
            r.balance_error,
            p.ledger_norm.error(&exact[r.case].energy),
        ]);
    }
    let order_rows = orders
        .iter()
        .map(|(c, s, o, b)| vec![*c as f64, scheme_index(*s), *o, *b])
        .collect();
    let reference_rows = exact
        .iter()
        .enumerate()
        .map(|(c, r)| {
            vec![
                c as f64,
                r.events as f64,
                r.steps as f64,
                r.movements() as f64,
                r.centre_of_mass_displacement,
                p.ledger_norm.error(&r.energy),
            ]
        })
        .collect();
    Ok(Figure {
        id: "convergence".into(),
        title: "Convergence of the fixed-step schemes to the exact solution".into(),
        caption: format!(
            "Forward Euler (the paper's scheme) and semi-implicit Euler against the exact event-driven solution (docs/model.md §4) for the Fig. 4A and Fig. 6 cases over t ∈ [0, {}], dt from {hi} to {lo} (1, 2, 5 per decade). Observed orders are Theil–Sen slopes (the median of pairwise slopes in log–log) over dt ≤ {} among the runs that make the exact solution's number of movements.",
            p.convergence_t_end, p.convergence_fit_dt_max
        ),
        comparison: format!(
            "The paper integrates with forward Euler at dt = 1e-3 and has no exact reference. Observed orders — {order_text}. Exact reference: {} and {} events, {} and {} movements.",
            exact[0].events,
            exact[1].events,
            exact[0].movements(),
            exact[1].movements(),
        ),
        parameters: vec![
            param("dt_max", hi),
            param("dt_min", lo),
            param("steps", fmt_list(&dts)),
            param("t_end", p.convergence_t_end),
            param("fit_dt_max", p.convergence_fit_dt_max),
            param("compression", p.compression),
            param("fig6_beta", p.fig6_beta),
            param("fig6_d", p.fig6_d),
            param("link", p.link),
            param("gamma_fb", p.gamma_fb),
            param("ledger_norm", p.ledger_norm),
        ],
        panels,
        tables: vec![
            Table {
                name: "convergence_errors".into(),
                columns: [
                    "case",
                    "scheme",
                    "dt",
                    "state_error",
                    "com_error",
                    "movements",
                    "exact_movements",
                    "balance_error",
                    "exact_balance_error",
                ]
                .map(String::from)
                .to_vec(),
                rows: table_rows,
                text: vec![],
            },
            Table {
                name: "convergence_orders".into(),
                columns: ["case", "scheme", "order_state", "order_balance"]
                    .map(String::from)
                    .to_vec(),
                rows: order_rows,
                text: vec![],
            },
            Table {
                name: "convergence_exact".into(),
                columns: [
                    "case",
                    "events",
                    "spans",
                    "movements",
                    "com_displacement",
                    "balance_error",
                ]
                .map(String::from)
                .to_vec(),
                rows: reference_rows,
                text: vec![],
            },
        ],
        claims: vec![claim],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_run_one_two_five_per_decade_and_hit_the_papers_step() {
        let dts = one_two_five(1e-1, 1e-5);
        assert_eq!(dts.len(), 13);
        assert_eq!(dts[0], 0.1);
        assert_eq!(*dts.last().unwrap(), 1e-5);
        assert!(dts.contains(&1e-3));
        assert!(dts.windows(2).all(|w| w[0] > w[1]));
        assert_eq!(one_two_five(3e-3, 1e-3), vec![2e-3, 1e-3]);
    }

    #[test]
    fn slope_of_a_power_law_is_its_exponent() {
        let pts: Vec<(f64, f64)> = [1e-3, 1e-4, 1e-5].iter().map(|&x| (x, 3.0 * x)).collect();
        assert!((slope(&pts) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn slope_ignores_one_point_on_another_branch() {
        // First order with one step whose error is of order one (a late stop): least squares
        // would give about 1.9; the median of pairwise slopes stays at 1.
        let mut pts: Vec<(f64, f64)> = [1e-4, 5e-5, 2e-5, 1e-5, 5e-6]
            .iter()
            .map(|&x| (x, 30.0 * x))
            .collect();
        pts[0].1 = 0.7;
        assert!((slope(&pts) - 1.0).abs() < 1e-12, "{}", slope(&pts));
    }
}
