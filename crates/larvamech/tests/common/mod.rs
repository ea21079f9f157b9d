//! Helpers shared by the integration tests.
#![allow(dead_code, missing_docs)]

use larvamech::*;

pub fn params(
    nodes: usize,
    topology: Topology,
    pinned: Vec<usize>,
    friction: FrictionParams,
    zeta: f64,
) -> ModelParams {
    ModelParams {
        body: BodyParams {
            nodes,
            topology,
            pinned,
        },
        friction,
        zeta,
        ..ModelParams::default()
    }
}

pub fn paper_friction(gamma_fb: f64) -> FrictionParams {
    FrictionParams {
        gamma: 0.9,
        gamma_fb,
        gamma_ks: 0.1,
    }
}

/// The Fig. 4A start: everything at rest, the head pushed back by `compression`.
pub fn head_compressed(n: usize, compression: f64) -> Vec<f64> {
    let mut x = vec![0.0; n];
    x[n - 1] = -compression;
    x
}

pub fn settings(scheme: Scheme, dt: f64, t_end: f64) -> RunSettings {
    RunSettings {
        scheme,
        dt,
        t_end,
        record_every: 1,
        stop_at_rest: false,
        ..RunSettings::default()
    }
}

/// `s` recording only the start and the end (the whole run as one stride).
pub fn ends_only(s: RunSettings) -> RunSettings {
    RunSettings {
        record_every: s.steps(),
        ..s
    }
}

pub fn simulate(
    p: ModelParams,
    controller: &dyn Controller,
    x: Vec<f64>,
    v: Vec<f64>,
    s: RunSettings,
) -> (RunResult, Trajectory) {
    let model = Model::new(p).expect("valid model");
    let initial = State::new(&model, x, v).expect("valid state");
    let mut traj = Trajectory::new(&model);
    let result = run(&model, controller, initial, s, &mut traj).expect("valid settings");
    (result, traj)
}
