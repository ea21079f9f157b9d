//! Fig. 7C (ours): where the gain that keeps the total energy constant lies under every reading
//! of Fig. 7A — the root β* of ΔE(β) = 0 by head–tail link, muscle limit `d`, `γ_fb`, start
//! compression and window (docs/model.md §6).
//!
//! The root search is the one Fig. 7A uses ([`energy_change_roots`]): ΔE on the grid
//! `0, step, …, max`, the first upward sign change, then bisection to the tolerance.

use crate::common::{Ctx, body, friction, head_compressed, param};
use crate::readings::{
    Job, LINKS, bisect_all, cell, delta_e, first_upward_bracket, grid_scheme, link_muscle,
    run_jobs, step_grid,
};
use crate::{Claim, Error, Figure, Panel, ReproduceParams, Table};
use larvamech::{ModelParams, RunSettings, Scheme, Topology};

/// One reading of Fig. 7A: the body and start whose energy change over `window` is measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EnergyReading {
    pub link: Topology,
    pub d: f64,
    pub gamma_fb: f64,
    pub compression: f64,
    pub window: f64,
}

impl EnergyReading {
    /// The same body and start (every choice but the window).
    fn same_body(&self, other: &EnergyReading) -> bool {
        self.link == other.link
            && self.d.to_bits() == other.d.to_bits()
            && self.gamma_fb.to_bits() == other.gamma_fb.to_bits()
            && self.compression.to_bits() == other.compression.to_bits()
    }

    /// The positive-feedback run of this reading at gain `beta` (ζ = 0, γ = 0.9, γ_ks = 0.1,
    /// the head pushed back by `compression`).
    pub fn job(&self, beta: f64) -> Job {
        Job::new(
            ModelParams {
                body: body(11, self.link, vec![]),
                friction: friction(self.gamma_fb, 0.1),
                zeta: 0.0,
                muscle_limit: self.d,
                ..ModelParams::default()
            },
            Some(beta),
            head_compressed(11, self.compression),
            vec![0.0; 11],
        )
    }
}

/// How roots of ΔE(β) are searched for: the grid, the bisection tolerance and the numerics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RootSearch {
    pub step: f64,
    pub max: f64,
    pub tol: f64,
    pub scheme: Scheme,
    pub dt: f64,
}

impl RootSearch {
    /// The search of a figure of the paper (Figs. 6 and 7A), in the figures' own scheme (the
    /// exact one if asked: a few dozen runs).
    pub fn of(p: &ReproduceParams) -> RootSearch {
        RootSearch {
            step: p.fig7_root_step,
            max: p.fig7_root_max,
            tol: p.fig7_root_tol,
            scheme: p.scheme,
            dt: p.dt,
        }
    }

    /// The search of the sensitivity grid (Fig. 7C: thousands of runs), in a fixed-step scheme
    /// ([`grid_scheme`]); equal to [`RootSearch::of`] unless the figures run exact.
    pub fn grid(p: &ReproduceParams) -> RootSearch {
        RootSearch {
            scheme: grid_scheme(p.scheme),
            ..RootSearch::of(p)
        }
    }

    fn settings(&self, t_end: f64) -> RunSettings {
        RunSettings {
            scheme: self.scheme,
            dt: self.dt,
            t_end,
            record_every: u64::MAX / 4,
            stop_at_rest: false,
            ..RunSettings::default()
        }
    }
}

/// ΔE over each reading's window at each gain, runs sharing a window batched together.
fn delta_e_at(
    ctx: &Ctx<'_>,
    search: &RootSearch,
    points: &[(EnergyReading, f64)],
) -> Result<Vec<f64>, Error> {
    let mut out = vec![f64::NAN; points.len()];
    let mut windows: Vec<f64> = points.iter().map(|(r, _)| r.window).collect();
    windows.sort_by(f64::total_cmp);
    windows.dedup();
    for w in windows {
        let idx: Vec<usize> = (0..points.len())
            .filter(|&k| points[k].0.window == w)
            .collect();
        let jobs: Vec<Job> = idx.iter().map(|&k| points[k].0.job(points[k].1)).collect();
        for (&k, r) in idx.iter().zip(run_jobs(ctx, &jobs, search.settings(w))?) {
            out[k] = delta_e(&r);
        }
    }
    Ok(out)
}

/// ΔE on the grid for every reading (`values[reading][k]` at `grid[k]`).
///
/// Readings that share a body and start are run once, to their longest window, with the
/// energy read at each shorter window on the way: the model is autonomous, so continuing a run
/// from the state it reached gives the bits of one uninterrupted run, as long as the steps add
/// up (otherwise the longer window is run from the start).
fn grid_values(
    ctx: &Ctx<'_>,
    search: &RootSearch,
    readings: &[EnergyReading],
    grid: &[f64],
) -> Result<Vec<Vec<f64>>, Error> {
    // Bodies (reading without window) in order of first appearance, each with its windows.
    let mut bodies: Vec<(EnergyReading, Vec<f64>)> = Vec::new();
    for r in readings {
        match bodies.iter_mut().find(|(b, _)| b.same_body(r)) {
            Some((_, ws)) => ws.push(r.window),
            None => bodies.push((*r, vec![r.window])),
        }
    }
    for (_, ws) in &mut bodies {
        ws.sort_by(f64::total_cmp);
        ws.dedup();
    }
    // One lane per (body, gain): its current state, the time reached, and E(0).
    struct Lane {
        body: usize,
        job: Job,
        t: f64,
        e0: f64,
        alive: bool,
    }
    let mut lanes: Vec<Lane> = Vec::new();
    for (b, (reading, _)) in bodies.iter().enumerate() {
        for &beta in grid {
            let job = reading.job(beta);
            let e0 =
                job.model.kinetic_energy(&job.start.v) + job.model.elastic_energy(&job.start.x);
            lanes.push(Lane {
                body: b,
                job,
                t: 0.0,
                e0,
                alive: true,
            });
        }
    }
    // ΔE by (body, window).
    let mut measured: Vec<Vec<(f64, Vec<f64>)>> = vec![Vec::new(); bodies.len()];
    let mut all_windows: Vec<f64> = bodies.iter().flat_map(|(_, ws)| ws.clone()).collect();
    all_windows.sort_by(f64::total_cmp);
    all_windows.dedup();
    for w in all_windows {
        let needed: Vec<usize> = (0..lanes.len())
            .filter(|&l| bodies[lanes[l].body].1.contains(&w))
            .collect();
        // Each lane runs on from where it is if the steps add up, else from its start.
        let chains = |t: f64| {
            search.scheme.is_fixed_step()
                && search.settings(w).steps()
                    == (if t > 0.0 {
                        search.settings(t).steps()
                    } else {
                        0
                    }) + search.settings(w - t).steps()
        };
        let mut by_span: Vec<(u64, Vec<usize>)> = Vec::new();
        for &l in &needed {
            if !lanes[l].alive {
                continue;
            }
            if lanes[l].t > 0.0 && !chains(lanes[l].t) {
                // Start over: reset to the original start.
                let reading = bodies[lanes[l].body].0;
                let beta = lanes[l].job.beta.expect("a feedback run");
                lanes[l].job = reading.job(beta);
                lanes[l].t = 0.0;
            }
            let span = (w - lanes[l].t).to_bits();
            match by_span.iter_mut().find(|(s, _)| *s == span) {
                Some((_, v)) => v.push(l),
                None => by_span.push((span, vec![l])),
            }
        }
        let mut values = vec![f64::NAN; lanes.len()];
        for (span, idx) in by_span {
            let jobs: Vec<Job> = idx.iter().map(|&l| lanes[l].job.clone()).collect();
            let results = run_jobs(ctx, &jobs, search.settings(f64::from_bits(span)))?;
            for (&l, r) in idx.iter().zip(results) {
                if r.divergence().is_some() {
                    lanes[l].alive = false;
                    continue;
                }
                values[l] = r.energy.kinetic + r.energy.elastic - lanes[l].e0;
                lanes[l].job.start =
                    larvamech::State::new(&lanes[l].job.model, r.state.x, r.state.v)?;
                lanes[l].t = w;
            }
        }
        for (b, m) in measured.iter_mut().enumerate() {
            if bodies[b].1.contains(&w) {
                let curve = (0..lanes.len())
                    .filter(|&l| lanes[l].body == b)
                    .map(|l| values[l])
                    .collect();
                m.push((w, curve));
            }
        }
    }
    Ok(readings
        .iter()
        .map(|r| {
            let b = bodies
                .iter()
                .position(|(body, _)| body.same_body(r))
                .expect("every reading has a body");
            measured[b]
                .iter()
                .find(|(w, _)| *w == r.window)
                .map(|(_, c)| c.clone())
                .expect("every window was measured")
        })
        .collect())
}

/// The root β* of ΔE(β) = 0 for every reading (the first upward sign change on the grid,
/// refined by bisection to the tolerance), with the grid and ΔE on it.
/// Every batch looks at the cancellation flag of `ctx`; a cancelled search remembers nothing.
#[allow(clippy::type_complexity)]
pub(crate) fn energy_change_roots(
    ctx: &Ctx<'_>,
    search: &RootSearch,
    readings: &[EnergyReading],
) -> Result<(Vec<f64>, Vec<Vec<f64>>, Vec<Option<f64>>), Error> {
    let grid = step_grid(search.step, search.max);
    // Each reading's curve and root are remembered: Figs. 6, 7A and 7C and the readings of
    // their claims ask for the same ones.
    let key = |r: &EnergyReading| format!("roots {r:?} {search:?}");
    type Found = (Vec<f64>, Option<f64>);
    let mut found: Vec<Option<Found>> = readings
        .iter()
        .map(|r| ctx.recall::<Found>(&key(r)))
        .collect();
    let missing: Vec<EnergyReading> = readings
        .iter()
        .zip(&found)
        .filter(|(_, f)| f.is_none())
        .map(|(r, _)| *r)
        .collect();
    if !missing.is_empty() {
        let values = grid_values(ctx, search, &missing, &grid)?;
        let brackets: Vec<Option<(f64, f64)>> = values
            .iter()
            .map(|v| first_upward_bracket(&grid, v))
            .collect();
        let roots = bisect_all(&brackets, search.tol, &|mids| {
            let points: Vec<(EnergyReading, f64)> =
                mids.iter().map(|&(k, beta)| (missing[k], beta)).collect();
            delta_e_at(ctx, search, &points)
        })?;
        for ((r, v), root) in missing.iter().zip(values).zip(roots) {
            for (k, f) in found.iter_mut().enumerate() {
                if f.is_none() && readings[k] == *r {
                    *f = Some((v.clone(), root));
                }
            }
            ctx.remember(key(r), (v, root));
        }
    }
    let (values, roots) = found
        .into_iter()
        .map(|f| f.expect("every reading was measured"))
        .unzip();
    Ok((grid, values, roots))
}

/// Every reading of the `fig7c` grid, in table order (link slowest, window fastest).
pub(crate) fn fig7c_readings(p: &ReproduceParams) -> Vec<EnergyReading> {
    let mut out = Vec::new();
    for link in LINKS {
        for &d in &p.fig7c_d.0 {
            for &gamma_fb in &p.fig7c_gamma_fb.0 {
                for &compression in &p.fig7c_compressions.0 {
                    for &window in &p.fig7c_windows.0 {
                        out.push(EnergyReading {
                            link,
                            d,
                            gamma_fb,
                            compression,
                            window,
                        });
                    }
                }
            }
        }
    }
    out
}

fn fmt_d(d: f64) -> String {
    if d.is_infinite() {
        "∞".into()
    } else {
        d.to_string()
    }
}

pub(crate) fn fig7c(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let search = RootSearch::grid(p);
    let readings = fig7c_readings(p);
    let (_, _, roots) = energy_change_roots(ctx, &search, &readings)?;
    let rows: Vec<Vec<f64>> = readings
        .iter()
        .zip(&roots)
        .map(|(r, root)| {
            vec![
                f64::NAN,
                f64::from(u8::from(link_muscle(r.link))),
                r.d,
                r.gamma_fb,
                r.compression,
                r.window,
                root.unwrap_or(f64::NAN),
            ]
        })
        .collect();
    let table = Table {
        name: "fig7c_roots".into(),
        columns: [
            "topology",
            "link_muscle",
            "d",
            "gamma_fb",
            "compression",
            "window",
            "beta_zero",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        text: vec![
            (
                0,
                readings.iter().map(|r| r.link.name().to_string()).collect(),
            ),
            (6, roots.iter().map(|r| cell(*r)).collect()),
        ],
    };
    // Heat map: a row per (link, d, γ_fb), a column per (compression, window).
    let inner = p.fig7c_compressions.0.len() * p.fig7c_windows.0.len();
    let row_labels: Vec<String> = readings
        .chunks(inner)
        .map(|c| {
            format!(
                "{}, d = {}, γ_fb = {}",
                c[0].link.name(),
                fmt_d(c[0].d),
                c[0].gamma_fb
            )
        })
        .collect();
    let col_labels: Vec<String> = readings[..inner]
        .iter()
        .map(|r| format!("c = {}, T = {}", r.compression, r.window))
        .collect();
    let values: Vec<Vec<f64>> = roots
        .chunks(inner)
        .map(|c| c.iter().map(|r| r.unwrap_or(f64::NAN)).collect())
        .collect();
    let found = roots.iter().filter(|r| r.is_some()).count();
    let near_paper: Vec<String> = readings
        .iter()
        .zip(&roots)
        .filter(|(_, r)| r.is_some_and(|b| (b - 0.105).abs() <= 0.01))
        .map(|(r, b)| {
            format!(
                "{} d = {} γ_fb = {} c = {} T = {}: {:.4}",
                r.link.name(),
                fmt_d(r.d),
                r.gamma_fb,
                r.compression,
                r.window,
                b.unwrap_or(f64::NAN)
            )
        })
        .collect();
    Ok(Figure {
        id: "fig7c".into(),
        title: "The zero-energy-change gain under every reading of Fig. 7A".into(),
        caption: format!(
            "The root β* of ΔE(β) = E(T) − E(0) = 0 (positive feedback, ζ = 0, γ = 0.9, γ_ks = 0.1, the head pushed back by c) by head–tail link, muscle limit d ∈ {{{}}}, γ_fb ∈ {{{}}}, start compression c ∈ {{{}}} and window T ∈ {{{}}}: the first upward sign change of ΔE on a {} grid over [0, {}], refined by bisection to {:e}. Black: no root on the grid.",
            p.fig7c_d
                .0
                .iter()
                .map(|d| fmt_d(*d))
                .collect::<Vec<_>>()
                .join(", "),
            p.fig7c_gamma_fb,
            p.fig7c_compressions,
            p.fig7c_windows,
            search.step,
            search.max,
            search.tol
        ),
        comparison: format!(
            "{found} of {} readings have a root on the grid. Readings within 0.01 of the paper's β = 0.105: {}.",
            readings.len(),
            if near_paper.is_empty() {
                "none".into()
            } else {
                near_paper.join("; ")
            }
        ),
        parameters: vec![
            param("links", LINKS.map(|t| t.name()).join(", ")),
            param("d", &p.fig7c_d),
            param("gamma_fb", &p.fig7c_gamma_fb),
            param("compression", &p.fig7c_compressions),
            param("window", &p.fig7c_windows),
            param(
                "beta grid",
                format!("0 to {} step {}", search.max, search.step),
            ),
            param("bisection tolerance", search.tol),
            param("scheme, dt", format!("{}, {}", search.scheme, search.dt)),
        ],
        panels: vec![Panel::Heatmap {
            title: "β* with ΔE(β*) = 0".into(),
            x_label: "start compression c, window T".into(),
            y_label: "link, d, γ_fb".into(),
            x: (0..inner).map(|k| k as f64).collect(),
            columns: col_labels,
            rows: row_labels,
            values,
            value_label: "β*".into(),
        }],
        tables: vec![table],
        claims: Vec::<Claim>::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A context with the default parameters and a flag nobody sets.
    fn with_ctx<T>(f: impl FnOnce(&Ctx<'_>) -> T) -> T {
        let p = ReproduceParams::default();
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let memo = crate::common::Memo::default();
        f(&Ctx::new(&p, &cancel, &memo))
    }

    fn search() -> RootSearch {
        RootSearch {
            step: 0.1,
            max: 0.3,
            tol: 1e-2,
            scheme: Scheme::Symplectic,
            dt: 1e-3,
        }
    }

    fn reading(link: Topology, window: f64) -> EnergyReading {
        EnergyReading {
            link,
            d: 0.1,
            gamma_fb: 0.4,
            compression: 2.0,
            window,
        }
    }

    #[test]
    fn a_longer_window_read_on_the_way_has_the_bits_of_an_uninterrupted_run() {
        let s = search();
        let grid = step_grid(s.step, s.max);
        let both = with_ctx(|c| {
            grid_values(
                c,
                &s,
                &[
                    reading(Topology::Rigid, 10.0),
                    reading(Topology::Rigid, 25.0),
                ],
                &grid,
            )
        })
        .unwrap();
        let alone =
            with_ctx(|c| grid_values(c, &s, &[reading(Topology::Rigid, 25.0)], &grid)).unwrap();
        let short =
            with_ctx(|c| grid_values(c, &s, &[reading(Topology::Rigid, 10.0)], &grid)).unwrap();
        assert_eq!(both[1], alone[0]);
        assert_eq!(both[0], short[0]);
        assert!(both[1].iter().all(|v| v.is_finite()));
    }

    #[test]
    fn every_root_is_a_sign_change_of_the_energy_change() {
        let s = search();
        let readings = [
            reading(Topology::Rigid, 20.0),
            reading(Topology::Ring, 20.0),
        ];
        let (_, _, roots) = with_ctx(|c| energy_change_roots(c, &s, &readings)).unwrap();
        for (r, root) in readings.iter().zip(roots) {
            let Some(b) = root else { continue };
            let at = with_ctx(|c| delta_e_at(c, &s, &[(*r, b - s.tol), (*r, b + s.tol)])).unwrap();
            assert!(
                at[0] < 0.0 && at[1] >= 0.0,
                "{r:?}: ΔE around {b} is {at:?}"
            );
        }
    }
}
