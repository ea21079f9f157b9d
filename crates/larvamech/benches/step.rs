//! Throughput of the fixed-step engines: one body, many bodies, and how the cost grows.
//!
//! Run with `cargo bench -p larvamech --bench step` (or `bench/run.sh`, which also measures the
//! NumPy and SciPy baselines in the same run and writes the ratios).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use larvamech::batch::run_batch;
use larvamech::*;
use rayon::prelude::*;
use std::hint::black_box;

const STEPS: u64 = 20_000;

fn model(n: usize, zeta: f64) -> Model {
    Model::new(ModelParams {
        body: BodyParams {
            nodes: n,
            topology: Topology::Ring,
            pinned: vec![],
        },
        // Frictionless, undamped: nothing comes to rest, so every run takes every step.
        friction: FrictionParams {
            gamma: 0.0,
            ..FrictionParams::default()
        },
        zeta,
        ..ModelParams::default()
    })
    .unwrap()
}

fn start(m: &Model) -> State {
    let n = m.nodes();
    let mut x = vec![0.0; n];
    x[n - 1] = -2.0;
    State::new(m, x, vec![0.0; n]).unwrap()
}

fn settings() -> RunSettings {
    RunSettings {
        scheme: Scheme::Symplectic,
        dt: 1e-3,
        t_end: STEPS as f64 * 1e-3,
        record_every: STEPS,
        stop_at_rest: false,
        ..RunSettings::default()
    }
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

criterion_group!(benches, one_body, batched);
criterion_main!(benches);
