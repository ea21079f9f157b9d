//! The batched engine gives, bit for bit, what the one-body path gives (which, for a `ring` or
//! `open` body of up to 32 nodes on a CPU with AVX-512, is the compact path with its nodes in
//! vector lanes): passive and feedback bodies, pinned nodes, any number of drives, each body its
//! own amplitudes, frequencies and phases.

mod common;
use common::*;
use larvamech::batch::{BatchError, LANES, run_batch};
use larvamech::*;
use proptest::prelude::*;

fn same(a: &RunResult, b: &RunResult) -> Result<(), String> {
    // Divergence values may be NaN, which is never equal to itself: compare the rest.
    let strip = |r: &RunResult| {
        let mut r = r.clone();
        if let Termination::Diverged(d) = &mut r.termination {
            d.value = if d.value.is_nan() { 0.0 } else { d.value };
        }
        if r.energy.balance_error.is_nan() {
            r.energy.balance_error = 0.0;
        }
        r
    };
    let (a, b) = (strip(a), strip(b));
    if format!("{a:?}") == format!("{b:?}") {
        Ok(())
    } else {
        Err(format!("batch {a:?}\none-body {b:?}"))
    }
}

#[derive(Debug, Clone)]
struct Case {
    zeta: f64,
    friction: FrictionParams,
    beta: Option<f64>,
    d: f64,
    compression: f64,
    drive: Option<(f64, f64, f64)>,
}

fn case() -> impl Strategy<Value = Case> {
    (
        0.0..1.5f64,
        prop_oneof![Just(0.0), 0.1..1.5f64],
        0.2..1.2f64,
        0.0..1.0f64,
        prop::option::of(0.0..0.5f64),
        prop_oneof![Just(f64::INFINITY), 0.05..1.0f64],
        0.3..3.0f64,
        prop::option::of((0.0..1.5f64, 0.1..2.5f64, 0.0..6.0f64)),
    )
        .prop_map(
            |(zeta, gamma, gamma_fb, gamma_ks, beta, d, compression, drive)| Case {
                zeta,
                friction: FrictionParams {
                    gamma,
                    gamma_fb,
                    gamma_ks,
                },
                beta,
                d,
                compression,
                drive,
            },
        )
}

fn compare(
    topology: Topology,
    pinned: Vec<usize>,
    scheme: Scheme,
    stop_at_rest: bool,
    cases: &[Case],
    with_drive: bool,
) -> Result<Vec<RunResult>, String> {
    let n = 11;
    let models: Vec<Model> = cases
        .iter()
        .map(|c| {
            let mut p = params(n, topology, pinned.clone(), c.friction, c.zeta);
            p.muscle_limit = c.d;
            if with_drive {
                let (amplitude, omega, phase) = c.drive.unwrap_or((0.5, 1.0, 0.0));
                // Two drives, overlapping on node 5: each node's force is their sum.
                p.drives = vec![
                    Drive {
                        nodes: vec![0, 5],
                        amplitude,
                        omega,
                        phase,
                    },
                    Drive {
                        nodes: vec![5, 9],
                        amplitude: 0.3 * amplitude,
                        omega: 2.7 * omega,
                        phase: 1.0 - phase,
                    },
                ];
            }
            Model::new(p).unwrap()
        })
        .collect();
    let controllers: Vec<Box<dyn Controller>> = cases
        .iter()
        .map(|c| match c.beta {
            Some(b) => Box::new(PositiveFeedback::new(b).unwrap()) as Box<dyn Controller>,
            None => Box::new(Passive),
        })
        .collect();
    let states: Vec<State> = cases
        .iter()
        .zip(&models)
        .map(|(c, m)| {
            let mut x = head_compressed(n, c.compression);
            for &i in &pinned {
                x[i] = 0.0;
            }
            State::new(m, x, vec![0.0; n]).unwrap()
        })
        .collect();
    let settings = RunSettings {
        scheme,
        dt: 1e-3,
        t_end: 15.0,
        record_every: 100,
        stop_at_rest,
        ..RunSettings::default()
    };
    let model_refs: Vec<&Model> = models.iter().collect();
    let controller_refs: Vec<&dyn Controller> = controllers.iter().map(|c| c.as_ref()).collect();
    let batch =
        run_batch(&model_refs, &controller_refs, &states, settings).map_err(|e| e.to_string())?;
    for k in 0..cases.len() {
        let one = run(
            &models[k],
            controllers[k].as_ref(),
            states[k].clone(),
            settings,
            &mut NoRecord,
        )
        .unwrap();
        same(&batch[k], &one).map_err(|e| format!("body {k} ({:?}): {e}", cases[k]))?;
    }
    Ok(batch)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn random_bodies_match_the_one_body_path(
        cases in prop::collection::vec(case(), 1..=(2 * LANES + 3)),
        topology in prop::sample::select(Topology::ALL.to_vec()),
        scheme in prop::sample::select(Scheme::FIXED_STEP.to_vec()),
        stop_at_rest in any::<bool>(),
        pinned in prop::sample::select(vec![vec![], vec![3], vec![3, 7]]),
        with_drive in any::<bool>(),
    ) {
        let stop = stop_at_rest && !with_drive;
        compare(topology, pinned, scheme, stop, &cases, with_drive).map_err(TestCaseError::fail)?;
    }
}

#[test]
fn diverging_and_resting_bodies_share_a_chunk_with_others() {
    let base = Case {
        zeta: 0.0,
        friction: paper_friction(0.9),
        beta: None,
        d: f64::INFINITY,
        compression: 2.0,
        drive: None,
    };
    let cases = vec![
        Case {
            beta: Some(3.0),
            ..base.clone()
        }, // diverges
        base.clone(), // comes to rest
        Case {
            beta: Some(0.105),
            d: 0.1,
            ..base.clone()
        },
        Case {
            friction: FrictionParams::none(),
            ..base.clone()
        },
    ];
    compare(
        Topology::Ring,
        vec![],
        Scheme::Symplectic,
        true,
        &cases,
        false,
    )
    .unwrap();
}

#[test]
fn incompatible_bodies_are_refused() {
    let a = Model::new(params(11, Topology::Ring, vec![], paper_friction(0.4), 0.0)).unwrap();
    let b = Model::new(params(11, Topology::Open, vec![], paper_friction(0.4), 0.0)).unwrap();
    let s = State::at_rest(&a);
    let err = run_batch(
        &[&a, &b],
        &[&Passive, &Passive],
        &[s.clone(), s.clone()],
        RunSettings::default(),
    )
    .unwrap_err();
    assert_eq!(
        err,
        BatchError::Incompatible {
            index: 1,
            what: "the topology"
        }
    );
}

#[test]
fn a_controller_without_a_lane_form_runs_on_the_one_body_path() {
    // A prescribed command between two feedback bodies: the batch runs it alone, as `run` does.
    let a = Model::new(params(11, Topology::Ring, vec![], paper_friction(0.4), 0.1)).unwrap();
    let mut x = head_compressed(11, 1.5);
    x[3] = 0.2;
    let s = State::new(&a, x, vec![0.0; 11]).unwrap();
    let prescribed = Prescribed::new(|t: f64, u: &mut [f64]| u.fill(0.1 * t.sin()));
    let feedback = PositiveFeedback::new(0.2).unwrap();
    let controllers: [&dyn Controller; 3] = [&feedback, &prescribed, &feedback];
    let settings = RunSettings {
        t_end: 10.0,
        ..RunSettings::default()
    };
    let batch = run_batch(
        &[&a, &a, &a],
        &controllers,
        &[s.clone(), s.clone(), s.clone()],
        settings,
    )
    .unwrap();
    for (k, c) in controllers.iter().enumerate() {
        let one = run(&a, *c, s.clone(), settings, &mut NoRecord).unwrap();
        same(&batch[k], &one).unwrap();
    }
    assert_ne!(format!("{:?}", batch[0]), format!("{:?}", batch[1]));
}

#[test]
fn lanes_freed_by_resting_bodies_take_the_next_ones() {
    // Twenty bodies that come to rest at different times: lanes are refilled as they free up,
    // and every result is still the one-body path's.
    let cases: Vec<Case> = (0..20)
        .map(|k| Case {
            zeta: 0.05 * k as f64,
            friction: paper_friction(if k % 2 == 0 { 0.4 } else { 0.9 }),
            beta: None,
            d: f64::INFINITY,
            compression: 1.0 + 0.1 * k as f64,
            drive: None,
        })
        .collect();
    compare(
        Topology::Ring,
        vec![],
        Scheme::Symplectic,
        true,
        &cases,
        false,
    )
    .unwrap();
    compare(Topology::Rigid, vec![], Scheme::Euler, true, &cases, false).unwrap();
}

#[test]
fn driven_bodies_loaded_at_any_step_match() {
    // Bodies that diverge early free their lanes, and the next driven bodies start there at
    // another step of the chunk's loop: each lane's drive is anchored at its own step count.
    let cases: Vec<Case> = (0..20)
        .map(|k| Case {
            // Every third body undamped under strong feedback: it diverges.
            zeta: if k % 3 == 0 { 0.0 } else { 0.03 * k as f64 },
            friction: paper_friction(0.4),
            beta: (k % 3 == 0).then_some(80.0 + k as f64),
            d: f64::INFINITY,
            compression: if k % 3 == 0 {
                2.0
            } else {
                0.5 + 0.05 * k as f64
            },
            drive: Some((0.2 + 0.05 * k as f64, 0.3 + 0.2 * k as f64, 0.1 * k as f64)),
        })
        .collect();
    for topology in [Topology::Ring, Topology::Open, Topology::Rigid] {
        let results = compare(topology, vec![4], Scheme::Symplectic, false, &cases, true).unwrap();
        let diverged = results
            .iter()
            .filter(|r| matches!(r.termination, Termination::Diverged(_)))
            .count();
        assert!(
            (1..cases.len()).contains(&diverged),
            "{topology}: {diverged} bodies diverged"
        );
    }
}
