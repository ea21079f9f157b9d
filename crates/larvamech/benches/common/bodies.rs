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

/// At rest, every node at 0 but the tail, stretched back to -2.
pub fn start(m: &Model) -> State {
    let n = m.nodes();
    let mut x = vec![0.0; n];
    x[n - 1] = -2.0;
    State::new(m, x, vec![0.0; n]).unwrap()
}
