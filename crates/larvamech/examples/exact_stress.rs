//! A random search for configurations the exact scheme handles badly: thousands of random
//! bodies (every topology, pinned nodes, frictions including γ_ks = 1 and none, damping, drives,
//! feedback with and without saturation, random starts), each run exactly; prints every run
//! that hits the event limit or whose ledger is off by more than 1e-9, then the worst ledger.
//!
//! `cargo run --release -p larvamech --example exact_stress -- [CASES] [SEED] [digest]`
//!
//! With `digest`, every run's result is printed in full (shortest round-trip decimals, so every
//! bit), to compare two builds of the scheme run for run.

use larvamech::*;

#[path = "support/cli.rs"]
mod cli;
use cli::{Args, say};

fn main() {
    let args = Args::new("exact_stress [CASES] [SEED] [digest]", 3);
    let cases: usize = args.get(0, "CASES", 3000, "a whole number", |_| true);
    // (xorshift from 0 stays at 0.)
    let mut seed: u64 = args.get(1, "SEED", 12345, "a whole number of at least 1", |s| {
        *s >= 1
    });
    let digest = args.choice(2, "the third argument", "none", &["digest"]) == "digest";
    // xorshift64: deterministic, no dependency.
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut worst, mut events, mut flagged) = (0.0f64, 0u64, 0usize);
    for case in 0..cases {
        let topology = Topology::ALL[(rnd() * 3.0) as usize % 3];
        let n = 3 + (rnd() * 12.0) as usize;
        let mut p = ModelParams::default();
        p.body.nodes = n;
        p.body.topology = topology;
        if rnd() < 0.3 {
            p.body.pinned = vec![(rnd() * n as f64) as usize % n];
        }
        p.friction.gamma = if rnd() < 0.1 { 0.0 } else { rnd() * 1.5 };
        p.friction.gamma_fb = 0.1 + rnd() * 1.2;
        p.friction.gamma_ks = if rnd() < 0.2 { 1.0 } else { rnd() };
        p.zeta = if rnd() < 0.3 { 0.0 } else { rnd() * 2.5 };
        p.muscle_limit = if rnd() < 0.5 {
            f64::INFINITY
        } else {
            rnd() * 0.5
        };
        if rnd() < 0.3 {
            p.drives = vec![Drive {
                nodes: vec![0],
                amplitude: rnd() * 2.0,
                omega: rnd() * 3.0,
                phase: rnd() * 6.0,
            }];
        }
        let beta = if rnd() < 0.4 { 0.0 } else { rnd() * 0.6 };
        let model = Model::new(p.clone()).expect("valid by construction");
        let controller = PositiveFeedback::new(beta).expect("valid gain");
        let mut x: Vec<f64> = (0..n).map(|_| (rnd() - 0.5) * 3.0).collect();
        let v: Vec<f64> = (0..n)
            .map(|_| {
                if rnd() < 0.5 {
                    0.0
                } else {
                    (rnd() - 0.5) * 2.0
                }
            })
            .collect();
        // Pinned nodes start at their rest position; `fitted` fixes up the velocities.
        for (xi, &pinned) in x.iter_mut().zip(model.pinned_mask()) {
            if pinned {
                *xi = 0.0;
            }
        }
        let initial = State::fitted(&model, x, v).expect("valid by construction");
        let settings = RunSettings {
            scheme: Scheme::Exact,
            dt: 0.01,
            t_end: 20.0,
            record_every: 37,
            max_events: 100_000,
            ..RunSettings::default()
        };
        let r = run(&model, &controller, initial, settings, &mut NoRecord).expect("valid");
        if digest {
            say!("case {case}: {r:?}");
        }
        events += r.events;
        let limit = matches!(r.termination, Termination::TooManyEvents { .. });
        if r.divergence().is_none() {
            worst = worst.max(r.energy.balance_error);
        }
        if limit || r.energy.balance_error > 1e-9 {
            flagged += 1;
            say!(
                "case {case}: {:?}, ledger {:.2e}, {} events, beta {beta}, {p:?}",
                r.termination,
                r.energy.balance_error,
                r.events
            );
        }
    }
    say!("{cases} cases, {flagged} flagged, {events} events, worst ledger {worst:.2e}");
}
