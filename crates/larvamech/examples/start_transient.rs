//! What a run from a local disturbance pays before the whole body moves, against the same steps
//! of a body that moves everywhere (the `scaling` benches' two starts, `benches/common/bodies.rs`):
//!
//! `cargo run --release -p larvamech --example start_transient -- [nodes]`   (default 101)
//!
//! From `start` (the tail alone stretched back by 2) the fixed step reaches one node further
//! each step, with values that fall off as `(dt²)^distance`; for a while the far nodes hold
//! numbers whose squares underflow (below ~1.5e-154), so the step's products are subnormal,
//! which x86 CPUs compute far slower. It prints how many state values are that small (or exactly
//! zero) after k steps from each start, and the best of 40 interleaved wall times of k-step runs
//! from both starts.

use larvamech::*;
use std::hint::black_box;
use std::time::Instant;

#[path = "../benches/common/bodies.rs"]
mod bodies;
use bodies::{fixed_steps, moving_start, ring, start};

#[path = "support/cli.rs"]
mod cli;
use cli::{Args, say};

/// The state values whose square underflows (nonzero, below `sqrt(f64::MIN_POSITIVE)`), and the
/// velocities exactly zero.
fn tiny_and_still(s: &State) -> (usize, usize) {
    let small = f64::MIN_POSITIVE.sqrt();
    let tiny =
        s.x.iter()
            .chain(&s.v)
            .filter(|v| **v != 0.0 && v.abs() < small)
            .count();
    (tiny, s.v.iter().filter(|v| **v == 0.0).count())
}

fn best_of(m: &Model, s: &State, steps: u64, rounds: &mut Vec<f64>) {
    let t = Instant::now();
    black_box(run(m, &Passive, s.clone(), fixed_steps(steps), &mut NoRecord).unwrap());
    rounds.push(t.elapsed().as_secs_f64());
}

fn main() {
    let args = Args::new("start_transient [NODES]", 1);
    let nodes: usize = args.get(0, "NODES", 101, "a whole number of at least 2", |n| *n >= 2);
    let m = ring(nodes, 0.01, 0.0, vec![]);
    let (local, moving) = (start(&m), moving_start(&m));
    say!("{nodes}-node frictionless ring, symplectic dt = 1e-3");
    say!("steps | from start: tiny values, still nodes | moving start: tiny, still");
    for k in [10u64, 50, 100, 200, 500, 1000, 2000, 5000] {
        let a = run(&m, &Passive, local.clone(), fixed_steps(k), &mut NoRecord).unwrap();
        let b = run(&m, &Passive, moving.clone(), fixed_steps(k), &mut NoRecord).unwrap();
        let (ta, sa) = tiny_and_still(&a.state);
        let (tb, sb) = tiny_and_still(&b.state);
        say!("{k:5} | {ta:5} {sa:5} | {tb:5} {sb:5}");
    }
    say!("steps | best of 40, µs: from start, moving start, difference");
    for k in [100u64, 500, 1000, 2000] {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for _ in 0..40 {
            best_of(&m, &local, k, &mut a);
            best_of(&m, &moving, k, &mut b);
        }
        let (a, b) = (
            a.into_iter().fold(f64::INFINITY, f64::min),
            b.into_iter().fold(f64::INFINITY, f64::min),
        );
        say!(
            "{k:5} | {:9.1} {:9.1} {:9.1}",
            a * 1e6,
            b * 1e6,
            (a - b) * 1e6
        );
    }
}
