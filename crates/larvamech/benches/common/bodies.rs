//! The bodies and the start state of the `step` benches, shared with `examples/paths.rs` (one
//! copy, so that what the example profiles is the bench's workload). In a subdirectory of
//! `benches/`, which Cargo does not take for a bench of its own.

use larvamech::*;

/// An `n`-node ring with damping `zeta`, friction `gamma` (γ_fb = 0.4, γ_ks the default) and
/// `drives`; the other parameters the defaults. With `gamma = 0` it is frictionless (γ_fb and
/// γ_ks then scale nothing).
pub fn ring(n: usize, zeta: f64, gamma: f64, drives: Vec<Drive>) -> Model {
    let mut p = ModelParams::default();
    p.body.nodes = n;
    p.body.topology = Topology::Ring;
    p.friction.gamma = gamma;
    p.friction.gamma_fb = 0.4;
    p.zeta = zeta;
    p.drives = drives;
    Model::new(p).unwrap()
}

/// `steps` symplectic steps of `dt = 1e-3`, one sample at the end, never stopped at rest: every
/// run takes every step.
pub fn fixed_steps(steps: u64) -> RunSettings {
    RunSettings {
        scheme: Scheme::Symplectic,
        dt: 1e-3,
        t_end: steps as f64 * 1e-3,
        record_every: steps,
        stop_at_rest: false,
        ..RunSettings::default()
    }
}

/// At rest, every node at 0 but the tail, stretched back to -2.
pub fn start(m: &Model) -> State {
    let n = m.nodes();
    let mut x = vec![0.0; n];
    x[n - 1] = -2.0;
    State::new(m, x, vec![0.0; n]).unwrap()
}

/// At rest, every node displaced by two sine waves over the body (one and three wavelengths):
/// every node feels a force from the first step, at the size of the motion.
///
/// The `scaling` group starts here rather than at [`start`]: from a tail stretched alone, the
/// step reaches one node further each step with values that fall off as `(dt²)^distance`, so
/// for hundreds of steps the far nodes hold numbers around `1e-200` whose squares and products
/// (the ledger's damper power, the strain rates) are subnormal, which this CPU computes far
/// slower; on a 1001-node body most nodes are still exactly at rest after 2 000 steps. That is a
/// cost of the start, not of a step of a moving body, which is what the group measures.
pub fn moving_start(m: &Model) -> State {
    let n = m.nodes();
    let turn = std::f64::consts::TAU / n as f64;
    let x = (0..n)
        .map(|i| {
            let a = turn * i as f64;
            0.3 * a.sin() + 0.1 * (3.0 * a + 1.0).sin()
        })
        .collect();
    State::new(m, x, vec![0.0; n]).unwrap()
}
