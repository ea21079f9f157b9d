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

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("driven", String::as_str);
    let steps: u64 = args.get(2).map_or(20_000, |s| s.parse().unwrap());
    let nodes: usize = args.get(3).map_or(101, |s| s.parse().unwrap());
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
        other => panic!(
            "unknown workload {other}: driven, plain, long, long_batched, scaling or scaling_batched"
        ),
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
    println!("{what}: {node_steps} node-steps");
}
