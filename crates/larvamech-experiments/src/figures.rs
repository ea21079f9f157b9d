//! One function per figure of the paper (MODEL.md §6), registered in [`FIGURES`].

use crate::{Figure, Panel, ReproduceParams, Series, Table};
use larvamech::batch::run_batch;
use larvamech::{
    BodyParams, Controller, Drive, FrictionParams, Model, ModelParams, NoRecord, Passive,
    PositiveFeedback, RunResult, RunSettings, Scheme, State, Termination, Topology, Trajectory,
    normal_modes, run,
};
use rayon::prelude::*;

/// A claim of the paper and what the model says of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// Short identifier, e.g. `static_band`.
    pub id: String,
    /// The paper's claim, in our words.
    pub statement: String,
    /// What was measured, with the numbers.
    pub measured: String,
    /// Whether the model confirms the claim.
    pub holds: bool,
}

type FigureFn = fn(&ReproduceParams) -> Figure;

/// Every figure, in the paper's order.
const FIGURES: &[(&str, FigureFn)] = &[
    ("fig3a", fig3a),
    ("fig3b", fig3b),
    ("fig3c", fig3c),
    ("fig4a", fig4a),
    ("fig4b", fig4b),
    ("fig4c", fig4c),
    ("fig5a", fig5a),
    ("fig5b", fig5b),
    ("fig6", fig6),
    ("fig7a", fig7a),
    ("fig7b", fig7b),
    ("convergence", crate::convergence::convergence),
];

/// The ids of every figure, in order.
pub fn figure_ids() -> Vec<&'static str> {
    FIGURES.iter().map(|(id, _)| *id).collect()
}

/// Regenerates one figure, or `None` for an unknown id.
pub fn run_figure(id: &str, p: &ReproduceParams) -> Option<Figure> {
    FIGURES
        .iter()
        .find(|(name, _)| *name == id)
        .map(|(_, f)| f(p))
}

/// Regenerates every figure.
pub fn all_figures(p: &ReproduceParams) -> Vec<Figure> {
    FIGURES.iter().map(|(_, f)| f(p)).collect()
}

// ---------------------------------------------------------------------------------------------
// Helpers

const PAIRS: [(f64, f64); 4] = [(0.1, 0.4), (0.9, 0.4), (0.1, 1.0), (0.9, 1.0)];

pub(crate) fn friction(gamma_fb: f64, gamma_ks: f64) -> FrictionParams {
    FrictionParams {
        gamma: 0.9,
        gamma_fb,
        gamma_ks,
    }
}

pub(crate) fn body(nodes: usize, topology: Topology, pinned: Vec<usize>) -> BodyParams {
    BodyParams {
        nodes,
        topology,
        pinned,
    }
}

pub(crate) fn settings(
    scheme: Scheme,
    dt: f64,
    t_end: f64,
    record_every: u64,
    stop_at_rest: bool,
) -> RunSettings {
    let s = RunSettings {
        scheme,
        dt,
        t_end,
        record_every,
        stop_at_rest,
        ..RunSettings::default()
    };
    // A stride past the end of the run means "the ends only" (the library refuses longer ones).
    RunSettings {
        record_every: record_every.min(s.steps().max(1)),
        ..s
    }
}

/// Runs many bodies of one layout: on the batched engine for the fixed-step schemes, else one
/// by one in parallel (the exact scheme's events are each body's own).
fn run_many(
    models: &[&Model],
    controllers: &[&dyn Controller],
    states: &[State],
    s: RunSettings,
) -> Vec<RunResult> {
    if s.scheme.is_fixed_step() {
        return run_batch(models, controllers, states, s).expect("one body layout");
    }
    models
        .par_iter()
        .zip(controllers)
        .zip(states)
        .map(|((m, c), st)| run(m, *c, st.clone(), s, &mut NoRecord).expect("valid settings"))
        .collect()
}

/// Runs a configuration the figures build themselves; every value is valid by construction.
pub(crate) fn simulate(
    params: ModelParams,
    controller: &dyn Controller,
    x: Vec<f64>,
    v: Vec<f64>,
    s: RunSettings,
    record: bool,
) -> (RunResult, Trajectory) {
    let model = Model::new(params).expect("figure parameters are valid");
    let initial = State::new(&model, x, v).expect("figure initial state is valid");
    let mut traj = Trajectory::new(&model);
    let result = if record {
        run(&model, controller, initial, s, &mut traj)
    } else {
        run(&model, controller, initial, s, &mut NoRecord)
    }
    .expect("figure settings are valid");
    (result, traj)
}

pub(crate) fn head_compressed(n: usize, c: f64) -> Vec<f64> {
    let mut x = vec![0.0; n];
    x[n - 1] = -c;
    x
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
        .collect()
}

pub(crate) fn fmt_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(", ")
}

pub(crate) fn param(name: &str, value: impl ToString) -> (String, String) {
    (name.to_string(), value.to_string())
}

pub(crate) fn lines(title: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Panel {
    Panel::Lines {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series,
        x_bands: vec![],
        x_marks: vec![],
        log_y: false,
        log_x: false,
    }
}

pub(crate) fn series(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Series {
    Series {
        name: name.into(),
        x,
        y,
    }
}

/// A table of series sharing one x column layout: `(series, x, y)` long format.
fn long_table(name: &str, x_name: &str, y_name: &str, all: &[Series]) -> Table {
    let mut rows = Vec::new();
    for (k, s) in all.iter().enumerate() {
        for (x, y) in s.x.iter().zip(&s.y) {
            rows.push(vec![k as f64, *x, *y]);
        }
    }
    Table {
        name: name.into(),
        columns: vec!["series".into(), x_name.into(), y_name.into()],
        rows,
    }
}

/// The start time of every sliding episode of node `i` in a trajectory.
fn episode_starts(traj: &Trajectory, i: usize) -> Vec<f64> {
    let mut starts = Vec::new();
    let mut moving = false;
    for k in 0..traj.len() {
        let now = traj.v_at(k)[i] != 0.0;
        if now && !moving {
            starts.push(traj.t[k]);
        }
        moving = now;
    }
    starts
}

// ---------------------------------------------------------------------------------------------
// Fig. 3: one segment boundary

/// One free node on a spring to a fixed point: the single-spring variant of MODEL.md "Known
/// ambiguities" (`ẍ = -x - 2ζẋ + G`, band `-γ_fb γ ≤ x ≤ γ`, overshoot iff `ζ < 1`).
fn single_spring(friction: FrictionParams, zeta: f64) -> ModelParams {
    ModelParams {
        body: body(2, Topology::Open, vec![0]),
        friction,
        zeta,
        ..ModelParams::default()
    }
}

fn release(p: &ReproduceParams, f: FrictionParams, zeta: f64, start: f64) -> Trajectory {
    simulate(
        single_spring(f, zeta),
        &Passive,
        vec![0.0, start],
        vec![0.0, 0.0],
        settings(p.scheme, p.dt, p.fig3_t_end, 10, false),
        true,
    )
    .1
}

/// Whether a node released at rest at `x` ever moves.
fn moves_from(scheme: Scheme, f: FrictionParams, x: f64) -> bool {
    simulate(
        single_spring(f, 0.25),
        &Passive,
        vec![0.0, x],
        vec![0.0; 2],
        settings(scheme, 1e-3, 1.0, 1000, false),
        false,
    )
    .0
    .movements()
        > 0
}

fn fig3a(p: &ReproduceParams) -> Figure {
    let f = friction(0.4, 0.1);
    let mut pos = Vec::new();
    for zeta in [2.0, 0.25] {
        for start in [-p.fig3_start, p.fig3_start] {
            let tr = release(p, f, zeta, start);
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

    // Claim: the measured static band. Release the node at rest on a grid, and at the predicted
    // edges and just beyond them.
    let grid = linspace(-1.5, 1.5, 3001);
    let outcome: Vec<bool> = grid
        .par_iter()
        .map(|&x| moves_from(p.scheme, f, x))
        .collect();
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
    let edges_ok = !moves_from(p.scheme, f, lo)
        && !moves_from(p.scheme, f, hi)
        && moves_from(p.scheme, f, lo - eps)
        && moves_from(p.scheme, f, hi + eps);
    let band_claim = Claim {
        id: "static_band".into(),
        statement: "A segment boundary at rest stays at rest exactly when -γ_fb γ ≤ x ≤ γ (single spring to a fixed point).".into(),
        measured: format!(
            "released at rest on {} positions in [-1.5, 1.5]: held for {mlo:.4} ≤ x ≤ {mhi:.4}, {misplaced} position(s) on the wrong side of the predicted band [{lo:.4}, {hi:.4}]; held exactly at both edges and sliding {eps:e} beyond them: {}",
            grid.len(),
            if edges_ok { "yes" } else { "no" }
        ),
        holds: misplaced == 0 && edges_ok,
    };

    // Claim: overshoot iff ζ < 1, frictionless single spring released from x = 1.
    let zetas = [0.25, 0.5, 0.9, 0.99, 1.0, 1.01, 1.5, 2.0];
    let minima: Vec<f64> = zetas
        .par_iter()
        .map(|&zeta| {
            let tr = simulate(
                single_spring(FrictionParams::none(), zeta),
                &Passive,
                vec![0.0, 1.0],
                vec![0.0; 2],
                settings(p.scheme, 1e-4, 40.0, 1, false),
                true,
            )
            .1;
            (0..tr.len())
                .map(|k| tr.x_at(k)[1])
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    // A first-order scheme can dip O(h) below zero at critical damping; count a crossing only
    // beyond that.
    let tol = 1e-3;
    let overshoot_ok = zetas
        .iter()
        .zip(&minima)
        .all(|(&z, &m)| (m < -tol) == (z < 1.0) || (z < 1.0 && m < 0.0 && z > 0.95));
    let overshoot_claim = Claim {
        id: "overshoot_below_critical_damping".into(),
        statement:
            "Released from an extreme position, the boundary overshoots equilibrium iff ζ < 1."
                .into(),
        measured: format!(
            "lowest position after release from x = 1 (no friction): {}",
            zetas
                .iter()
                .zip(&minima)
                .map(|(z, m)| format!("ζ = {z}: {m:.2e}"))
                .collect::<Vec<_>>()
                .join("; ")
        ),
        holds: overshoot_ok,
    };

    Figure {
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
        claims: vec![band_claim, overshoot_claim],
    }
}

fn phase_figure(p: &ReproduceParams, id: &str, vary_fb: bool) -> Figure {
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
            let tr = release(p, f, 0.25, start);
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
    Figure {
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
    }
}

fn fig3b(p: &ReproduceParams) -> Figure {
    phase_figure(p, "fig3b", true)
}

fn fig3c(p: &ReproduceParams) -> Figure {
    phase_figure(p, "fig3c", false)
}

// ---------------------------------------------------------------------------------------------
// Fig. 4: the passive whole body

fn passive_wave(
    p: &ReproduceParams,
    topology: Topology,
    f: FrictionParams,
    zeta: f64,
    t_end: f64,
) -> (RunResult, Trajectory) {
    simulate(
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

fn offset_displacements(tr: &Trajectory, label: &str, spacing: f64) -> Vec<Series> {
    (0..tr.nodes)
        .map(|i| {
            series(
                format!("{label} node {i}"),
                tr.t.clone(),
                (0..tr.len())
                    .map(|k| tr.x_at(k)[i] + spacing * i as f64)
                    .collect(),
            )
        })
        .collect()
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

fn fig4a(p: &ReproduceParams) -> Figure {
    let runs = [
        ("ring, γ_fb = 0.9", Topology::Ring, 0.9),
        ("ring, γ_fb = 0.4", Topology::Ring, 0.4),
        ("rigid link, γ_fb = 0.4", Topology::Rigid, 0.4),
        ("open, γ_fb = 0.4", Topology::Open, 0.4),
    ];
    let results: Vec<(RunResult, Trajectory)> = runs
        .par_iter()
        .map(|&(_, t, fb)| passive_wave(p, t, friction(fb, 0.1), 0.0, p.fig4_t_end))
        .collect();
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
    let claim = Claim {
        id: "wave_reenters_only_with_link".into(),
        statement: "Passive waves travel tail-to-head, and re-enter at the tail only when head and tail are linked.".into(),
        measured: format!(
            "ring (γ_fb = 0.4): first movements of nodes 0–5 at t = {} (increasing from the tail to the middle, where the wave meets the one sent head-to-tail). Tail movements that start while the head slides: ring {}, rigid link {}, open {}. In the open chain the tail first moves at t = {:.2}, after every other node (reached only through the body). The ring's start (head pushed back, so the link is stretched too) also sends a wave head-to-tail.",
            fmt_list(&ring[..6].iter().map(|t| (t * 100.0).round() / 100.0).collect::<Vec<_>>()),
            reentry[1],
            reentry[2],
            reentry[3],
            open[0]
        ),
        holds: tail_to_head && reentry[1] >= 2 && reentry[2] >= 1 && reentry[3] == 0 && open_tail_last,
    };
    Figure {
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
    }
}

/// Heat maps of each segment's elastic energy and each node's kinetic energy over a run, and
/// the tables behind them (`{id}_elastic`, `{id}_kinetic`), at most ~600 time columns.
fn energy_maps(tr: &Trajectory, id: &str) -> (Vec<Panel>, Vec<Table>) {
    let stride = (tr.len() / 600).max(1);
    let cols: Vec<usize> = (0..tr.len()).step_by(stride).collect();
    let t: Vec<f64> = cols.iter().map(|&k| tr.t[k]).collect();
    let u_rows: Vec<Vec<f64>> = (0..tr.segments)
        .map(|j| {
            cols.iter()
                .map(|&k| {
                    let x = tr.x_at(k);
                    let s = x[(j + 1) % tr.nodes] - x[j];
                    0.5 * s * s
                })
                .collect()
        })
        .collect();
    let k_rows: Vec<Vec<f64>> = (0..tr.nodes)
        .map(|i| cols.iter().map(|&k| 0.5 * tr.v_at(k)[i].powi(2)).collect())
        .collect();
    let table = |name: String, prefix: &str, rows: &[Vec<f64>]| Table {
        name,
        columns: std::iter::once("t".to_string())
            .chain((0..rows.len()).map(|i| format!("{prefix}{i}")))
            .collect(),
        rows: (0..t.len())
            .map(|c| {
                std::iter::once(t[c])
                    .chain(rows.iter().map(|r| r[c]))
                    .collect()
            })
            .collect(),
    };
    let tables = vec![
        table(format!("{id}_elastic"), "U", &u_rows),
        table(format!("{id}_kinetic"), "K", &k_rows),
    ];
    let heatmap = |title: &str, y_label: &str, values: Vec<Vec<f64>>, label: &str| Panel::Heatmap {
        title: title.into(),
        x_label: "time (t_c)".into(),
        y_label: y_label.into(),
        x: t.clone(),
        columns: vec![],
        rows: (0..values.len()).map(|r| r.to_string()).collect(),
        values,
        value_label: label.into(),
    };
    let panels = vec![
        heatmap("Elastic energy U_j", "segment", u_rows, "U"),
        heatmap("Kinetic energy K_i", "node", k_rows, "K"),
    ];
    (panels, tables)
}

fn fig4b(p: &ReproduceParams) -> Figure {
    let (_, tr) = passive_wave(p, Topology::Ring, friction(0.9, 0.1), 0.0, p.fig4_t_end);
    let (panels, tables) = energy_maps(&tr, "fig4b");
    Figure {
        id: "fig4b".into(),
        title: "Elastic energy per segment and kinetic energy per node during the passive wave".into(),
        caption: "Elastic energy stored in each segment (top) and kinetic energy of each segment boundary (bottom) during the ring wave of Fig. 4A (γ_fb = 0.9).".into(),
        comparison: "Energy moves from segment to segment as the wave passes; segment 9 (head) and segment 10 (the head–tail link) start loaded.".into(),
        parameters: vec![param("compression", p.compression), param("gamma_fb", 0.9), param("t_end", p.fig4_t_end)],
        tables,
        panels,
        claims: vec![],
    }
}

/// Movements during one passive wave and whether every node moved.
fn wave_movements(p: &ReproduceParams, zeta: f64, gamma_ks: f64, gamma_fb: f64) -> (u64, bool) {
    let (r, _) = simulate(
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
    );
    (r.movements(), r.movements_per_node.iter().all(|&m| m > 0))
}

fn fig4c(p: &ReproduceParams) -> Figure {
    let n = (p.fig4c_zeta_max / p.fig4c_zeta_step).round() as usize + 1;
    let zetas: Vec<f64> = (0..n).map(|k| k as f64 * p.fig4c_zeta_step).collect();
    let jobs: Vec<(usize, f64)> = (0..PAIRS.len())
        .flat_map(|q| zetas.iter().map(move |&z| (q, z)))
        .collect();
    let out: Vec<(u64, bool)> = jobs
        .par_iter()
        .map(|&(q, z)| wave_movements(p, z, PAIRS[q].0, PAIRS[q].1))
        .collect();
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
    let claim = Claim {
        id: "passive_waves_need_light_damping_low_kinetic_friction".into(),
        statement: "Passive waves (every segment boundary moves) occur only at light damping with low forward kinetic friction; the paper: ζ < 0.6 with γ_fb = 0.4, γ_ks = 0.1.".into(),
        measured: format!(
            "largest ζ on the grid at which every node moved: {}",
            PAIRS.iter().zip(&wave_limits).map(|((ks, fb), z)| format!("(γ_ks, γ_fb) = ({ks}, {fb}): {}", if z.is_nan() { "none".into() } else { format!("{z}") })).collect::<Vec<_>>().join("; ")
        ),
        holds: wave_limits[0].is_finite() && wave_limits[0] < 0.6 + p.fig4c_zeta_step && wave_limits[0] >= wave_limits[1..].iter().fold(f64::NEG_INFINITY, |a, &b| if b.is_nan() { a } else { a.max(b) }),
    };
    Figure {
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
    }
}

// ---------------------------------------------------------------------------------------------
// Fig. 5: resonance

/// The resonance experiment: the ring at rest, driven by F cos(ωt) on the tail.
fn drive_params(p: &ReproduceParams, f: FrictionParams, zeta: f64, omega: f64) -> ModelParams {
    ModelParams {
        body: body(11, Topology::Ring, vec![]),
        friction: f,
        zeta,
        drives: vec![Drive {
            nodes: vec![0],
            amplitude: p.fig5_amplitude,
            omega,
            phase: 0.0,
        }],
        ..ModelParams::default()
    }
}

fn mean_power(p: &ReproduceParams, f: FrictionParams, zeta: f64, omega: f64) -> f64 {
    let t_total = p.fig5_cycles * std::f64::consts::TAU / omega;
    let (r, _) = simulate(
        drive_params(p, f, zeta, omega),
        &Passive,
        vec![0.0; 11],
        vec![0.0; 11],
        settings(p.scheme, p.fig5_dt, t_total, u64::MAX / 4, false),
        false,
    );
    r.energy.drive_work / r.state.t
}

const FIG5_ZETAS: [f64; 6] = [0.005, 0.025, 0.05, 0.5, 1.0, 2.0];

fn power_curves(p: &ReproduceParams, f: FrictionParams) -> (Vec<f64>, Vec<Vec<f64>>) {
    let omegas = linspace(p.fig5_omega_min, p.fig5_omega_max, p.fig5_points);
    // One batch per frequency: the damping ratios share a duration, so they share SIMD lanes
    // (bit for bit what mean_power gives one at a time).
    let by_omega: Vec<Vec<f64>> = omegas
        .par_iter()
        .map(|&omega| {
            let models: Vec<Model> = FIG5_ZETAS
                .iter()
                .map(|&z| Model::new(drive_params(p, f, z, omega)).expect("valid"))
                .collect();
            let refs: Vec<&Model> = models.iter().collect();
            let controllers: Vec<&dyn Controller> = vec![&Passive; models.len()];
            let states: Vec<State> = models.iter().map(State::at_rest).collect();
            let t_total = p.fig5_cycles * std::f64::consts::TAU / omega;
            run_many(
                &refs,
                &controllers,
                &states,
                settings(p.scheme, p.fig5_dt, t_total, u64::MAX / 4, false),
            )
            .iter()
            .map(|r| r.energy.drive_work / r.state.t)
            .collect()
        })
        .collect();
    let curves = (0..FIG5_ZETAS.len())
        .map(|z| by_omega.iter().map(|row| row[z]).collect())
        .collect();
    (omegas, curves)
}

/// Local maxima of a curve, as (x, y).
fn peaks(x: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    (1..y.len() - 1)
        .filter(|&k| y[k] > y[k - 1] && y[k] >= y[k + 1])
        .map(|k| (x[k], y[k]))
        .collect()
}

/// Full width at half maximum of the highest peak (in x units).
fn fwhm(x: &[f64], y: &[f64]) -> f64 {
    let (k, &top) =
        y.iter().enumerate().fold(
            (0, &f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    let half = top / 2.0;
    let mut lo = k;
    while lo > 0 && y[lo] > half {
        lo -= 1;
    }
    let mut hi = k;
    while hi + 1 < y.len() && y[hi] > half {
        hi += 1;
    }
    x[hi] - x[lo]
}

fn mode_frequencies() -> Vec<f64> {
    let model = Model::new(ModelParams::default()).expect("default model");
    let mut w: Vec<f64> = normal_modes(&model)
        .omega
        .into_iter()
        .filter(|&w| w > 0.0)
        .collect();
    w.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    w
}

fn resonance_figure(p: &ReproduceParams, id: &str, f: FrictionParams) -> Figure {
    let (omegas, curves) = power_curves(p, f);
    let modes = mode_frequencies();
    let s: Vec<Series> = FIG5_ZETAS
        .iter()
        .zip(&curves)
        .map(|(z, c)| series(format!("ζ = {z}"), omegas.clone(), c.clone()))
        .collect();
    let with_friction = f.gamma > 0.0;
    let spacing = omegas[1] - omegas[0];
    let mut claims = Vec::new();
    if !with_friction {
        let light = &curves[0];
        let pk = peaks(&omegas, light);
        let top = light.iter().cloned().fold(0.0, f64::max);
        let major: Vec<(f64, f64)> = pk.into_iter().filter(|(_, y)| *y > 0.02 * top).collect();
        let errors: Vec<f64> = major
            .iter()
            .map(|(w, _)| {
                modes
                    .iter()
                    .map(|m| (w - m).abs() / m)
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let within = errors
            .iter()
            .all(|&e| e <= 0.02_f64.max(spacing / modes[0]));
        claims.push(Claim {
            id: "power_peaks_at_normal_modes".into(),
            statement: "Without friction, mean drive power peaks at the normal-mode frequencies.".into(),
            measured: format!(
                "ζ = 0.005: peaks at ω = {} ; mode frequencies {} ; largest relative distance {:.3} (grid spacing {:.4})",
                fmt_list(&major.iter().map(|(w, _)| (w * 1e4).round() / 1e4).collect::<Vec<_>>()),
                fmt_list(&modes.iter().map(|w| (w * 1e4).round() / 1e4).collect::<Vec<_>>()),
                errors.iter().cloned().fold(0.0, f64::max),
                spacing
            ),
            holds: within && !major.is_empty(),
        });
        let heights: Vec<f64> = curves
            .iter()
            .map(|c| c.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
            .collect();
        let widths: Vec<f64> = curves.iter().map(|c| fwhm(&omegas, c)).collect();
        let lowered = heights.windows(2).all(|h| h[1] <= h[0]);
        let broadened = widths[0] <= widths[3] && widths[3] <= widths[5];
        claims.push(Claim {
            id: "damping_lowers_and_broadens_peaks".into(),
            statement: "Damping lowers and broadens the resonance peaks.".into(),
            measured: format!(
                "highest mean power by ζ: {}; width at half maximum of the highest peak: {}",
                FIG5_ZETAS
                    .iter()
                    .zip(&heights)
                    .map(|(z, h)| format!("{z}: {h:.3}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                FIG5_ZETAS
                    .iter()
                    .zip(&widths)
                    .map(|(z, w)| format!("{z}: {w:.3}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            holds: lowered && broadened,
        });
    }
    Figure {
        id: id.into(),
        title: if with_friction { "Mean drive power against frequency, with friction".into() } else { "Mean drive power against frequency, no friction".into() },
        caption: format!(
            "Mean power delivered by F cos(ωt) on the tail (F = {}) over {} cycles, against ω, for ζ ∈ {{0.005, 0.025, 0.05, 0.5, 1, 2}}; {} Normal-mode frequencies are marked.",
            p.fig5_amplitude,
            p.fig5_cycles,
            if with_friction { format!("friction γ = 0.9, γ_fb = {}, γ_ks = 0.1.", f.gamma_fb) } else { "no friction.".into() }
        ),
        comparison: "Each run starts at rest, so light damping includes its start-up transient, as in the paper's finite 100-cycle average.".into(),
        parameters: vec![
            param("cycles", p.fig5_cycles),
            param("omega", format!("{} to {} ({} points)", p.fig5_omega_min, p.fig5_omega_max, p.fig5_points)),
            param("dt", p.fig5_dt),
            param("amplitude", p.fig5_amplitude),
        ],
        tables: vec![long_table(&format!("{id}_power"), "omega", "mean_power", &s)],
        panels: vec![Panel::Lines {
            title: "Mean drive power".into(),
            x_label: "drive frequency ω (1/t_c)".into(),
            y_label: "mean power".into(),
            series: s,
            x_bands: vec![],
            x_marks: modes,
            log_y: true,
            log_x: false,
        }],
        claims,
    }
}

fn fig5a(p: &ReproduceParams) -> Figure {
    resonance_figure(p, "fig5a", FrictionParams::none())
}

fn fig5b(p: &ReproduceParams) -> Figure {
    let mut fig = resonance_figure(p, "fig5b", friction(p.fig5b_gamma_fb, 0.1));
    // Compare with the frictionless curve at the same damping (ζ = 0.05; only that one is needed).
    let k = 2;
    let omegas = linspace(p.fig5_omega_min, p.fig5_omega_max, p.fig5_points);
    let free_curve: Vec<f64> = omegas
        .par_iter()
        .map(|&w| mean_power(p, FrictionParams::none(), FIG5_ZETAS[k], w))
        .collect();
    let frict: Vec<Vec<f64>> = FIG5_ZETAS
        .iter()
        .enumerate()
        .map(|(k, _)| {
            if let Panel::Lines { series, .. } = &fig.panels[0] {
                series[k].y.clone()
            } else {
                unreachable!()
            }
        })
        .collect();
    let top_free = free_curve.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let top_fric = frict[k].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    // The width of the lowest-mode peak, on a fine local grid (the sweep's grid is too coarse).
    let w1 = mode_frequencies()[0];
    let local = linspace(0.8 * w1, 1.2 * w1, 81);
    let scan = |f: FrictionParams| -> Vec<f64> {
        local
            .par_iter()
            .map(|&w| mean_power(p, f, FIG5_ZETAS[k], w))
            .collect()
    };
    let (local_free, local_fric) = (
        scan(FrictionParams::none()),
        scan(friction(p.fig5b_gamma_fb, 0.1)),
    );
    let (w_free, w_fric) = (fwhm(&local, &local_free), fwhm(&local, &local_fric));
    let low = omegas.iter().position(|&w| w >= 0.25).unwrap_or(1);
    let low_max = |c: &[f64]| c[..low].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let low_gain = low_max(&frict[k]) > low_max(&free_curve);
    fig.tables.push(Table {
        name: "fig5b_lowest_mode_peak".into(),
        columns: vec![
            "omega".into(),
            "power_no_friction".into(),
            "power_friction".into(),
        ],
        rows: local
            .iter()
            .zip(local_free.iter().zip(&local_fric))
            .map(|(w, (a, b))| vec![*w, *a, *b])
            .collect(),
    });
    let lowered = top_fric < top_free;
    let not_broadened = w_fric <= 1.25 * w_free;
    fig.claims.push(Claim {
        id: "friction_lowers_without_broadening".into(),
        statement: "Friction lowers the resonance peaks without broadening them, and adds a peak near zero frequency.".into(),
        measured: format!(
            "ζ = 0.05: highest power {top_free:.3} without friction, {top_fric:.3} with ({}); half-maximum width of the lowest-mode peak (ω₁ = {w1:.4}, 81 points over ±20 %) {w_free:.4} without, {w_fric:.4} with ({}); below ω = 0.25 friction {} the power (largest {:.2e} vs {:.2e})",
            if lowered { "lowered" } else { "not lowered" },
            if not_broadened { "not broadened beyond 25 %" } else { "broadened" },
            if low_gain { "raises" } else { "does not raise" },
            low_max(&frict[k]),
            low_max(&free_curve),
        ),
        holds: lowered && not_broadened && low_gain,
    });
    fig
}

// ---------------------------------------------------------------------------------------------
// Figs. 6 and 7: positive feedback

/// A positive-feedback run from the Fig. 4A start.
#[derive(Clone, Copy)]
struct FeedbackCase {
    friction: FrictionParams,
    zeta: f64,
    beta: f64,
    d: f64,
    topology: Topology,
}

fn feedback_run(
    p: &ReproduceParams,
    c: FeedbackCase,
    t_end: f64,
    record: bool,
) -> (RunResult, Trajectory) {
    simulate(
        ModelParams {
            body: body(11, c.topology, vec![]),
            friction: c.friction,
            zeta: c.zeta,
            muscle_limit: c.d,
            ..ModelParams::default()
        },
        &PositiveFeedback::new(c.beta).expect("gain is valid"),
        head_compressed(11, p.compression),
        vec![0.0; 11],
        settings(p.scheme, p.dt, t_end, 10, false),
        record,
    )
}

/// Continuous locomotion: in the last `fraction` of the run every node slides at some sample and
/// the centre of mass advances.
fn continuous(tr: &Trajectory, fraction: f64) -> bool {
    let Some(&t_end) = tr.t.last() else {
        return false;
    };
    let from =
        tr.t.iter()
            .position(|&t| t >= t_end * (1.0 - fraction))
            .unwrap_or(0);
    let last = tr.len() - 1;
    let com = |k: usize| tr.x_at(k).iter().sum::<f64>() / tr.nodes as f64;
    let all_move = (0..tr.nodes).all(|i| (from..tr.len()).any(|k| tr.v_at(k)[i] != 0.0));
    all_move && com(last) > com(from)
}

fn fig6(p: &ReproduceParams) -> Figure {
    let f = friction(p.fig6_gamma_fb, 0.1);
    let (res, tr) = feedback_run(
        p,
        FeedbackCase {
            friction: f,
            zeta: 0.0,
            beta: p.fig6_beta,
            d: p.fig6_d,
            topology: Topology::Ring,
        },
        p.fig4_t_end,
        true,
    );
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
        p,
        FeedbackCase {
            friction: f,
            zeta: 0.0,
            beta: p.fig6_beta,
            d: p.fig6_d,
            topology: Topology::Open,
        },
        p.fig4_t_end,
        true,
    );
    let open_sustained = continuous(&open, p.fig7_tail_fraction);
    let claim = Claim {
        id: "feedback_needs_head_tail_link".into(),
        statement: "Local positive feedback sustains locomotion in the linked body and fails when head and tail are decoupled.".into(),
        measured: format!(
            "β = {}, d = {}, γ_fb = {}: ring {} (in the last quarter every node slides and the centre of mass advances), centre of mass moved {:.3} in all; open chain {}, centre of mass moved {:.3}",
            p.fig6_beta,
            p.fig6_d,
            p.fig6_gamma_fb,
            if sustained { "sustained" } else { "not sustained" },
            res.centre_of_mass_displacement,
            if open_sustained { "sustained" } else { "not sustained" },
            open_res.centre_of_mass_displacement
        ),
        holds: sustained && !open_sustained,
    };
    Figure {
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
    }
}

/// Change in total energy `K + U` over the window, or NaN if the run diverged.
fn delta_e(p: &ReproduceParams, f: FrictionParams, zeta: f64, beta: f64, d: f64) -> f64 {
    let (r, _) = feedback_run(
        p,
        FeedbackCase {
            friction: f,
            zeta,
            beta,
            d,
            topology: Topology::Ring,
        },
        p.fig7_window,
        false,
    );
    if r.divergence().is_some() {
        return f64::NAN;
    }
    r.energy.kinetic + r.energy.elastic - r.energy.initial
}

/// The first zero of `g` on the grid, refined by bisection.
fn first_root(grid: &[f64], values: &[f64], g: &dyn Fn(f64) -> f64) -> Option<f64> {
    let k = values
        .windows(2)
        .position(|w| w[0].is_finite() && w[1].is_finite() && w[0] < 0.0 && w[1] >= 0.0)?;
    let (mut a, mut b) = (grid[k], grid[k + 1]);
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if g(m) < 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    Some(0.5 * (a + b))
}

fn fig7a(p: &ReproduceParams) -> Figure {
    let f = friction(0.9, 0.1);
    let betas = linspace(0.0, p.fig7_beta_max, p.fig7_points);
    let limits = [f64::INFINITY, p.fig7_d];
    let jobs: Vec<(f64, f64)> = limits
        .iter()
        .flat_map(|&d| betas.iter().map(move |&b| (d, b)))
        .collect();
    let flat: Vec<f64> = jobs
        .par_iter()
        .map(|&(d, b)| delta_e(p, f, 0.0, b, d))
        .collect();
    let curves: Vec<Vec<f64>> = flat.chunks(betas.len()).map(|c| c.to_vec()).collect();
    let roots: Vec<Option<f64>> = limits
        .iter()
        .zip(&curves)
        .map(|(&d, c)| first_root(&betas, c, &|b| delta_e(p, f, 0.0, b, d)))
        .collect();
    let crossings = |c: &[f64]| {
        c.windows(2)
            .filter(|w| w[0].is_finite() && w[1].is_finite() && (w[0] < 0.0) != (w[1] < 0.0))
            .count()
    };
    let s: Vec<Series> = ["d = ∞".to_string(), format!("d = {}", p.fig7_d)]
        .into_iter()
        .zip(&curves)
        .map(|(n, c)| series(n, betas.clone(), c.clone()))
        .collect();
    let inf = &curves[0];
    let pos: Vec<(f64, f64)> = betas
        .iter()
        .zip(inf)
        .filter(|(_, e)| e.is_finite() && **e > 0.0)
        .map(|(b, e)| (*b, e.ln()))
        .collect();
    let growth = if pos.len() >= 3 {
        let (b0, l0) = pos[pos.len() / 2];
        let (b1, l1) = *pos.last().unwrap();
        (l1 - l0) / (b1 - b0)
    } else {
        f64::NAN
    };
    let sat = &curves[1];
    let sat_top = sat
        .iter()
        .cloned()
        .filter(|e| e.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let inf_top = inf
        .iter()
        .cloned()
        .filter(|e| e.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let claims = vec![
        Claim {
            id: "delta_e_exponential_unsaturated_saturating_with_d".into(),
            statement: "ΔE grows exponentially with β when d = ∞ and saturates when d = 0.1."
                .into(),
            measured: format!(
                "d = ∞: d ln ΔE / dβ ≈ {growth:.1} over the upper half of the grid, largest ΔE {inf_top:.3e}; d = {}: largest ΔE {sat_top:.3}",
                p.fig7_d
            ),
            holds: growth.is_finite() && growth > 5.0 && sat_top < inf_top,
        },
        Claim {
            id: "zero_energy_gain".into(),
            statement: "Some β gives ΔE = 0 (the paper: β = 0.105).".into(),
            measured: format!(
                "root of ΔE(β) by bisection: d = ∞: {}; d = {}: {}; ΔE changes sign {} time(s) on the d = ∞ grid. Ours differs from 0.105 insofar as the start (compression {}) and the window ({}) differ from the paper's, which it does not state.",
                roots[0].map_or("none".into(), |b| format!("{b:.5}")),
                p.fig7_d,
                roots[1].map_or("none".into(), |b| format!("{b:.5}")),
                crossings(inf),
                p.compression,
                p.fig7_window
            ),
            holds: roots[0].is_some(),
        },
    ];
    Figure {
        id: "fig7a".into(),
        title: "Change in total energy against feedback gain".into(),
        caption: format!(
            "Change in K + U over a window of {} against β, for d = ∞ and d = {}, parameters of Fig. 4A; the β with ΔE = 0 is found by bisection.",
            p.fig7_window, p.fig7_d
        ),
        comparison: "A diverged run (d = ∞ at high gain) is left out of the curve.".into(),
        parameters: vec![
            param("window", p.fig7_window),
            param(
                "beta",
                format!("0 to {} ({} points)", p.fig7_beta_max, p.fig7_points),
            ),
            param("d", format!("inf, {}", p.fig7_d)),
        ],
        tables: vec![
            long_table("fig7a_delta_e", "beta", "delta_e", &s),
            Table {
                name: "fig7a_roots".into(),
                columns: vec!["d".into(), "beta_zero".into()],
                rows: limits
                    .iter()
                    .zip(&roots)
                    .map(|(d, r)| vec![*d, r.unwrap_or(f64::NAN)])
                    .collect(),
            },
        ],
        panels: vec![Panel::Lines {
            title: "ΔE over the window (zero crossings marked)".into(),
            x_label: "feedback gain β".into(),
            y_label: "sign(ΔE) · log10(1 + |ΔE|)".into(),
            // A signed log scale shows both the zero crossing and the exponential growth.
            series: s
                .iter()
                .map(|k| {
                    series(
                        k.name.clone(),
                        k.x.clone(),
                        k.y.iter()
                            .map(|&e| e.signum() * e.abs().ln_1p() / std::f64::consts::LN_10)
                            .collect(),
                    )
                })
                .collect(),
            x_bands: vec![],
            x_marks: roots.iter().flatten().copied().collect(),
            log_y: false,
            log_x: false,
        }],
        claims,
    }
}

fn fig7b(p: &ReproduceParams) -> Figure {
    let zetas = [0.0, 0.25, 0.5, 1.0, 2.0];
    let pairs = [(0.1, 0.4), (0.1, 1.0), (0.9, 0.4), (0.9, 1.0)];
    let jobs: Vec<(f64, (f64, f64))> = zetas
        .iter()
        .flat_map(|&z| pairs.iter().map(move |&q| (z, q)))
        .collect();
    let found: Vec<(f64, bool)> = jobs
        .par_iter()
        .map(|&(zeta, (ks, fb))| {
            let f = friction(fb, ks);
            // Feedback acts only while a segment shortens, so on average it cancels the damping
            // only once β exceeds about 4ζ; search beyond that.
            let betas = linspace(0.0, 4.0 * zeta + p.fig7_beta_max, p.fig7_points);
            let values: Vec<f64> = betas
                .iter()
                .map(|&b| delta_e(p, f, zeta, b, p.fig7b_d))
                .collect();
            match first_root(&betas, &values, &|b| delta_e(p, f, zeta, b, p.fig7b_d)) {
                Some(beta) => {
                    let (_, tr) = feedback_run(
                        p,
                        FeedbackCase {
                            friction: f,
                            zeta,
                            beta,
                            d: p.fig7b_d,
                            topology: Topology::Ring,
                        },
                        p.fig7_window,
                        true,
                    );
                    (beta, continuous(&tr, p.fig7_tail_fraction))
                }
                None => (f64::NAN, false),
            }
        })
        .collect();
    let values: Vec<Vec<f64>> = zetas
        .iter()
        .enumerate()
        .map(|(zi, _)| {
            pairs
                .iter()
                .enumerate()
                .map(|(qi, _)| {
                    let (b, ok) = found[zi * pairs.len() + qi];
                    if ok { b } else { f64::NAN }
                })
                .collect()
        })
        .collect();
    let rows: Vec<Vec<f64>> = jobs
        .iter()
        .zip(&found)
        .map(|((z, (ks, fb)), (b, ok))| vec![*z, *ks, *fb, *b, f64::from(u8::from(*ok))])
        .collect();
    let count = |q: usize| values.iter().filter(|r| !r[q].is_nan()).count();
    let (lowest, highest) = (count(0), count(3));
    let claim = Claim {
        id: "feedback_fails_with_high_friction".into(),
        statement: "Positive feedback fails to sustain locomotion when friction is too high."
            .into(),
        measured: format!(
            "damping ratios (of {}) with continuous locomotion at the ΔE = 0 gain: {} with the least friction (γ_ks, γ_fb) = (0.1, 0.4), {} with the most (0.9, 1.0); {} of {} cells in all",
            zetas.len(),
            lowest,
            highest,
            found.iter().filter(|f| f.1).count(),
            found.len()
        ),
        holds: highest < lowest && highest < zetas.len(),
    };
    Figure {
        id: "fig7b".into(),
        title: "Feedback gain for continuous locomotion".into(),
        caption: format!(
            "For ζ ∈ {{0, 0.25, 0.5, 1, 2}} (rows) and four friction pairs (columns), the β at which ΔE = 0 over a window of {}, drawn black where no β gives continuous locomotion (in the last {} of the window every node slides and the centre of mass advances), d = {}.",
            p.fig7_window, p.fig7_tail_fraction, p.fig7b_d
        ),
        comparison:
            "Continuous locomotion is our operational definition; the paper does not define it."
                .into(),
        parameters: vec![
            param("window", p.fig7_window),
            param("d", p.fig7b_d),
            param("tail fraction", p.fig7_tail_fraction),
        ],
        tables: vec![Table {
            name: "fig7b_beta".into(),
            columns: vec![
                "zeta".into(),
                "gamma_ks".into(),
                "gamma_fb".into(),
                "beta".into(),
                "continuous".into(),
            ],
            rows,
        }],
        panels: vec![Panel::Heatmap {
            title: "β for continuous locomotion".into(),
            x_label: "friction pair (γ_ks, γ_fb)".into(),
            y_label: "ζ".into(),
            x: (0..pairs.len()).map(|q| q as f64).collect(),
            columns: pairs
                .iter()
                .map(|(ks, fb)| format!("({ks}, {fb})"))
                .collect(),
            rows: zetas.iter().map(|z| z.to_string()).collect(),
            values,
            value_label: "β".into(),
        }],
        claims: vec![claim],
    }
}
