//! The pieces every figure builds its bodies and runs from: friction, body layouts, run
//! settings, the Fig. 4A start, grids.

use larvamech::{BodyParams, FrictionParams, RunSettings, Scheme, Topology};

/// Friction with the paper's static friction `γ = 0.9` (docs/model.md §2).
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

/// The Fig. 4A start: every node at rest at 0 except the head, pushed back by `c`.
pub(crate) fn head_compressed(n: usize, c: f64) -> Vec<f64> {
    let mut x = vec![0.0; n];
    x[n - 1] = -c;
    x
}

/// `n ≥ 2` evenly spaced points from `a` to `b`, both included.
pub(crate) fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
        .collect()
}
