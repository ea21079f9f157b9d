//! Throughput of the fixed-step engines: one body, many bodies, and how the cost grows.
//!
//! Run with `cargo bench -p larvamech --bench step` (or `bench/run.sh`, which also measures the
//! NumPy and SciPy baselines in the same run and writes the ratios).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use larvamech::batch::run_batch;
use larvamech::*;
use rayon::prelude::*;
use std::hint::black_box;

#[path = "common/bodies.rs"]
mod bodies;
use bodies::{fixed_steps, moving_start, ring, start};

const STEPS: u64 = 20_000;

/// The frictionless ring of `n` nodes, damping `zeta`: nothing comes to rest, so every run takes
/// every step.
fn model(n: usize, zeta: f64) -> Model {
    ring(n, zeta, 0.0, vec![])
}

/// Fig. 6's body: the paper's friction (γ_fb = 0.4) and saturating muscles (d = 0.1), driven by
/// positive feedback (β = 0.105) — crawling that never comes to rest, with every stick–slip
/// decision and the muscle clamp in play.
fn crawling() -> Model {
    let mut p = ModelParams::default();
    p.body.topology = Topology::Ring;
    p.friction.gamma_fb = 0.4;
    p.muscle_limit = 0.1;
    Model::new(p).unwrap()
}

/// The driven body of #15 (and of `bench/baseline.c`): the 11-node ring with the paper's
/// friction (γ = 0.9, γ_fb = 0.4, γ_ks = 0.1), damping `zeta`, driven on the tail by
/// `F cos(ωt + φ)`.
fn driven(zeta: f64, amplitude: f64, omega: f64, phase: f64) -> Model {
    let drive = Drive {
        nodes: vec![0],
        amplitude,
        omega,
        phase,
    };
    ring(11, zeta, 0.9, vec![drive])
}

/// The frictionless ring of `model(11, 0.01)` with its middle node pinned.
fn pinned() -> Model {
    let mut p = model(11, 0.01).params().clone();
    p.body.pinned = vec![5];
    Model::new(p).unwrap()
}

fn settings() -> RunSettings {
    fixed_steps(STEPS)
}

fn one_body(c: &mut Criterion) {
    let mut g = c.benchmark_group("one_body");
    for n in [5, 11, 21, 51, 101] {
        let m = model(n, 0.01);
        let s = start(&m);
        g.throughput(Throughput::Elements(STEPS));
        g.bench_with_input(BenchmarkId::new("symplectic_steps", n), &n, |b, _| {
            b.iter(|| {
                black_box(
                    run(&m, &Passive, s.clone(), settings(), &mut NoRecord)
                        .unwrap()
                        .steps,
                )
            })
        });
    }
    let with_drive = driven(0.1, 1.0, 1.0, 0.0);
    // The same body without its drive: what the drive itself costs.
    let mut p = with_drive.params().clone();
    p.drives.clear();
    let without = Model::new(p).unwrap();
    for (name, m) in [
        ("driven_steps", with_drive),
        ("friction_steps", without),
        ("pinned_steps", pinned()),
    ] {
        let s = start(&m);
        g.bench_with_input(BenchmarkId::new(name, 11), &11, |b, _| {
            b.iter(|| {
                black_box(
                    run(&m, &Passive, s.clone(), settings(), &mut NoRecord)
                        .unwrap()
                        .steps,
                )
            })
        });
    }
    let feedback = PositiveFeedback::new(0.105).unwrap();
    // Fig. 6 on the ring, and on the rigid link of the paper's text (the default body).
    let ring = crawling();
    let mut p = ring.params().clone();
    p.body.topology = Topology::Rigid;
    let rigid = Model::new(p).unwrap();
    for (name, m) in [("crawling_steps", ring), ("crawling_rigid_steps", rigid)] {
        let s = start(&m);
        g.bench_with_input(BenchmarkId::new(name, 11), &11, |b, _| {
            b.iter(|| {
                black_box(
                    run(&m, &feedback, s.clone(), settings(), &mut NoRecord)
                        .unwrap()
                        .steps,
                )
            })
        });
    }
    g.finish();
}

fn batched(c: &mut Criterion) {
    let mut g = c.benchmark_group("batched");
    g.sample_size(10);
    for (n, bodies) in [
        (11, 8),
        (11, 64),
        (11, 512),
        (5, 64),
        (21, 64),
        (51, 64),
        (101, 64),
    ] {
        let models: Vec<Model> = (0..bodies)
            .map(|k| model(n, 0.01 + 1e-4 * k as f64))
            .collect();
        let refs: Vec<&Model> = models.iter().collect();
        let ctrls: Vec<&dyn Controller> = vec![&Passive; bodies];
        let states: Vec<State> = models.iter().map(start).collect();
        g.throughput(Throughput::Elements(STEPS * (bodies * n) as u64));
        g.bench_with_input(
            BenchmarkId::new(format!("node_steps_one_core_n{n}"), bodies),
            &bodies,
            |b, _| {
                b.iter(|| black_box(run_batch(&refs, &ctrls, &states, settings()).unwrap().len()))
            },
        );
        if n == 11 && bodies == 512 {
            // The same bodies crawling: Fig. 6's friction, muscles and feedback, each body
            // with its own gain.
            let models: Vec<Model> = (0..bodies).map(|_| crawling()).collect();
            let gains: Vec<PositiveFeedback> = (0..bodies)
                .map(|k| PositiveFeedback::new(0.1 + 1e-4 * k as f64).unwrap())
                .collect();
            let refs: Vec<&Model> = models.iter().collect();
            let ctrls: Vec<&dyn Controller> = gains.iter().map(|g| g as &dyn Controller).collect();
            let states: Vec<State> = models.iter().map(start).collect();
            g.bench_with_input(
                BenchmarkId::new("crawling_one_core_n11", bodies),
                &bodies,
                |b, _| {
                    b.iter(|| {
                        black_box(run_batch(&refs, &ctrls, &states, settings()).unwrap().len())
                    })
                },
            );
        }
        if n == 11 && bodies == 512 {
            // Driven bodies, each its own damping (ζ from 0 to 0.5), frequency and phase.
            let models: Vec<Model> = (0..bodies)
                .map(|k| {
                    let f = k as f64 / (bodies - 1) as f64;
                    driven(0.5 * f, 1.0, 0.5 + f, 0.01 * k as f64)
                })
                .collect();
            let refs: Vec<&Model> = models.iter().collect();
            let ctrls: Vec<&dyn Controller> = vec![&Passive; bodies];
            let states: Vec<State> = models.iter().map(start).collect();
            g.bench_with_input(
                BenchmarkId::new("driven_one_core_n11", bodies),
                &bodies,
                |b, _| {
                    b.iter(|| {
                        black_box(run_batch(&refs, &ctrls, &states, settings()).unwrap().len())
                    })
                },
            );
        }
        if n == 11 && bodies == 512 {
            g.bench_with_input(
                BenchmarkId::new(format!("node_steps_all_cores_n{n}"), bodies),
                &bodies,
                |b, _| {
                    b.iter(|| {
                        let chunks: Vec<usize> = (0..bodies).step_by(64).collect();
                        let done: usize = chunks
                            .par_iter()
                            .map(|&k| {
                                let e = (k + 64).min(bodies);
                                run_batch(&refs[k..e], &ctrls[k..e], &states[k..e], settings())
                                    .unwrap()
                                    .len()
                            })
                            .sum();
                        black_box(done)
                    })
                },
            );
        }
    }
    g.finish();
}

/// The exact scheme against semi-implicit Euler at the paper's step, on whole runs: the Fig. 4A
/// passive wave to rest (both frictions), and 40 time units of Fig. 6 feedback locomotion.
fn exact_vs_fixed_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("exact");
    g.sample_size(20);
    let fig4a = |gamma_fb: f64| {
        let mut p = ModelParams::default();
        p.body.topology = Topology::Ring;
        p.friction.gamma_fb = gamma_fb;
        Model::new(p).unwrap()
    };
    let fig6 = {
        let mut p = ModelParams::default();
        p.body.topology = Topology::Ring;
        p.friction.gamma_fb = 0.4;
        p.muscle_limit = 0.1;
        Model::new(p).unwrap()
    };
    let feedback = PositiveFeedback::new(0.105).unwrap();
    let cases: [(&str, Model, &dyn Controller, bool); 3] = [
        ("fig4a_gfb0.9_to_rest", fig4a(0.9), &Passive, true),
        ("fig4a_gfb0.4_to_rest", fig4a(0.4), &Passive, true),
        ("fig6_40_time_units", fig6, &feedback, false),
    ];
    for (name, m, controller, to_rest) in &cases {
        let s = start(m);
        for (scheme, label) in [
            (Scheme::Exact, "exact"),
            (Scheme::Symplectic, "symplectic_dt1e-3"),
        ] {
            let t_end: f64 = if *to_rest { 100.0 } else { 40.0 };
            let settings = RunSettings {
                scheme,
                dt: 1e-3,
                t_end,
                // The ends only.
                record_every: (t_end / 1e-3).round() as u64,
                stop_at_rest: *to_rest,
                ..RunSettings::default()
            };
            g.bench_with_input(BenchmarkId::new(label, name), name, |b, _| {
                b.iter(|| {
                    black_box(
                        run(m, *controller, s.clone(), settings, &mut NoRecord)
                            .unwrap()
                            .movements(),
                    )
                })
            });
        }
    }
    g.finish();
}

/// Steps per iteration of the `scaling` group: fewer, so that N = 1001 fits.
const SCALING_STEPS: u64 = 2_000;

/// How the cost of a step grows with the node count (#15 target 3): the frictionless ring of
/// `one_body`, one body and 64 bodies batched, N from 5 to 1001 (33 is the first size past the
/// compact one-body path), every node moving from the start (`moving_start`: why not `start`).
fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10);
    let short = RunSettings {
        t_end: SCALING_STEPS as f64 * 1e-3,
        record_every: SCALING_STEPS,
        ..settings()
    };
    for n in [5, 11, 21, 32, 33, 51, 101, 201, 501, 1001] {
        let m = model(n, 0.01);
        let s = moving_start(&m);
        g.throughput(Throughput::Elements(SCALING_STEPS * n as u64));
        g.bench_with_input(BenchmarkId::new("one_body", n), &n, |b, _| {
            b.iter(|| {
                black_box(
                    run(&m, &Passive, s.clone(), short, &mut NoRecord)
                        .unwrap()
                        .steps,
                )
            })
        });
        let bodies = 64;
        let models: Vec<Model> = (0..bodies)
            .map(|k| model(n, 0.01 + 1e-4 * k as f64))
            .collect();
        let refs: Vec<&Model> = models.iter().collect();
        let ctrls: Vec<&dyn Controller> = vec![&Passive; bodies];
        let states: Vec<State> = models.iter().map(moving_start).collect();
        g.throughput(Throughput::Elements(SCALING_STEPS * (bodies * n) as u64));
        g.bench_with_input(BenchmarkId::new("batched_64", n), &n, |b, _| {
            b.iter(|| black_box(run_batch(&refs, &ctrls, &states, short).unwrap().len()))
        });
    }
    g.finish();
}

criterion_group!(benches, one_body, batched, exact_vs_fixed_step, scaling);
criterion_main!(benches);
