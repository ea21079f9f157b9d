//! The `exact` benchmark's Fig. 6 run (40 time units of feedback locomotion on the ring), for
//! profiling: `cargo run --release -p larvamech --example exact_fig6 -- [REPEATS] [exact|symplectic]`.
//! Prints the event and span counts, the ledger and the final state.

use larvamech::*;

#[path = "support/cli.rs"]
mod cli;
use cli::{Args, say};

fn main() {
    let args = Args::new("exact_fig6 [REPEATS] [exact|symplectic]", 2);
    let repeats: u32 = args.get(0, "REPEATS", 1, "a whole number of at least 1", |r| *r >= 1);
    let scheme = match args.choice(1, "the scheme", "exact", &["exact", "symplectic"]) {
        "symplectic" => Scheme::Symplectic,
        _ => Scheme::Exact,
    };
    let mut p = ModelParams::default();
    p.body.topology = Topology::Ring;
    p.friction.gamma_fb = 0.4;
    p.muscle_limit = 0.1;
    let m = Model::new(p).unwrap();
    let n = m.nodes();
    let mut x = vec![0.0; n];
    x[n - 1] = -2.0;
    let s = State::new(&m, x, vec![0.0; n]).unwrap();
    let feedback = PositiveFeedback::new(0.105).unwrap();
    let settings = RunSettings {
        scheme,
        dt: 1e-3,
        t_end: 40.0,
        record_every: 40_000,
        stop_at_rest: false,
        ..RunSettings::default()
    };
    let start = std::time::Instant::now();
    let mut last = None;
    for _ in 0..repeats {
        last = Some(run(&m, &feedback, s.clone(), settings, &mut NoRecord).unwrap());
    }
    let elapsed = start.elapsed();
    let r = last.unwrap();
    say!("{:?} per run", elapsed / repeats);
    say!("{r:#?}");
}
