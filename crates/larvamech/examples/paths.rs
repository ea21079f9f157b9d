//! The workloads of the `batched/driven_one_core_n11` and `scaling/one_body/101` benches, one at
//! a time and of a size to run under a profiler or `valgrind --tool=callgrind` (instruction
//! counts per node-step, whatever else the machine does):
//!
//! `cargo run --release -p larvamech --example paths -- driven|plain|long|long_batched|scaling|scaling_batched [steps] [nodes]`
//!
//! `driven`: 64 driven 11-node rings in the batch (the bench's bodies, ζ 0–0.5, ω 0.5–1.5, φ per
//! body, friction); `plain`: 64 frictionless undriven 11-node rings in the batch; `long`: one
//! frictionless 101-node ring on the long-body path; `long_batched`: 64 of them in the batch.
//! `nodes` (default 101) sets the node count of `long` and `long_batched` (the `scaling` group's
//! sizes: 201, 501, 1001). `scaling` and `scaling_batched` are the `scaling` group's workloads
//! themselves: `long` and `long_batched` started from `moving_start` (every node moving from
//! the first step) rather than from the stretched tail, at any `nodes` from 2 (what
//! `bench/scaling_instructions.sh` counts). It prints the node-steps taken, to divide a count
//! by.

use larvamech::batch::run_batch;
use larvamech::*;

// The benches' builders (`benches/step.rs`), one copy for both.
#[path = "../benches/common/bodies.rs"]
mod bodies;
use bodies::{fixed_steps, moving_start, ring, start};

#[path = "support/cli.rs"]
mod cli;
use cli::{Args, say};

fn main() {
    let args = Args::new(
        "paths [driven|plain|long|long_batched|scaling|scaling_batched] [STEPS] [NODES]",
        3,
    );
    let what = args.choice(
        0,
        "the workload",
        "driven",
        &[
            "driven",
            "plain",
            "long",
            "long_batched",
            "scaling",
            "scaling_batched",
        ],
    );
    let steps: u64 = args.get(1, "STEPS", 20_000, "a whole number of at least 1", |s| {
        *s >= 1
    });
    let nodes: usize = args.get(2, "NODES", 101, "a whole number of at least 2", |n| *n >= 2);
    let settings = fixed_steps(steps);
    let bodies = 64;
    let models: Vec<Model> = match what {
        "driven" => (0..bodies)
            .map(|k| {
                let f = k as f64 / (bodies - 1) as f64;
                let drive = Drive {
                    nodes: vec![0],
                    amplitude: 1.0,
                    omega: 0.5 + f,
                    phase: 0.01 * k as f64,
                };
                ring(11, 0.5 * f, 0.9, vec![drive])
            })
            .collect(),
        "plain" => (0..bodies)
            .map(|k| ring(11, 0.01 + 1e-4 * k as f64, 0.0, vec![]))
            .collect(),
        "long" | "scaling" => vec![ring(nodes, 0.01, 0.0, vec![])],
        "long_batched" | "scaling_batched" => (0..bodies)
            .map(|k| ring(nodes, 0.01 + 1e-4 * k as f64, 0.0, vec![]))
            .collect(),
        _ => unreachable!("`Args::choice` accepts only the workloads above"),
    };
    let first = if what.starts_with("scaling") {
        moving_start
    } else {
        start
    };
    let states: Vec<State> = models.iter().map(first).collect();
    let node_steps: u64 = if what == "long" || what == "scaling" {
        let r = run(
            &models[0],
            &Passive,
            states[0].clone(),
            settings,
            &mut NoRecord,
        )
        .unwrap();
        r.steps * models[0].nodes() as u64
    } else {
        let refs: Vec<&Model> = models.iter().collect();
        let ctrls: Vec<&dyn Controller> = vec![&Passive; models.len()];
        run_batch(&refs, &ctrls, &states, settings)
            .unwrap()
            .iter()
            .map(|r| r.steps * r.state.x.len() as u64)
            .sum()
    };
    say!("{what}: {node_steps} node-steps");
}
