//! Driving runs: cancelling them, refusing settings that do not fit, dating divergences, and a
//! `Simulation` that owns what it runs.

mod common;
use common::*;
use larvamech::batch::{BatchError, run_batch, run_batch_cancellable};
use larvamech::*;
use std::thread;
use std::time::Duration;

fn model(topology: Topology, gamma: f64) -> Model {
    let friction = FrictionParams {
        gamma,
        ..paper_friction(0.4)
    };
    Model::new(params(11, topology, vec![], friction, 0.01)).unwrap()
}

fn start(m: &Model) -> State {
    let mut x = head_compressed(11, 2.0);
    if m.topology() == Topology::Rigid {
        x[0] = x[10];
    }
    State::new(m, x, vec![0.0; 11]).unwrap()
}

/// A run far too long to finish in a test (10⁹ steps).
fn endless(scheme: Scheme) -> RunSettings {
    RunSettings {
        scheme,
        t_end: 1e6,
        record_every: 1_000_000,
        ..RunSettings::default()
    }
}

fn cancel_soon() -> Cancel {
    let cancel = Cancel::new();
    let remote = cancel.clone();
    thread::spawn(move || {
        thread::sleep(Duration::from_millis(300));
        remote.cancel();
    });
    cancel
}

#[test]
fn a_cancelled_run_keeps_the_state_it_reached_on_every_path() {
    // Frictionless ring (the compact path on AVX-512), rigid (the generic kernel), and exact.
    for (topology, scheme) in [
        (Topology::Ring, Scheme::Symplectic),
        (Topology::Rigid, Scheme::Euler),
        (Topology::Ring, Scheme::Exact),
    ] {
        let m = model(topology, 0.0);
        let mut tr = Trajectory::new(&m);
        let r = run_cancellable(
            &m,
            &Passive,
            start(&m),
            endless(scheme),
            &mut tr,
            &cancel_soon(),
        )
        .unwrap();
        assert_eq!(r.termination, Termination::Cancelled, "{topology} {scheme}");
        assert!(
            r.state.t > 0.0 && r.state.t < 1e6,
            "{topology} {scheme}: t = {}",
            r.state.t
        );
        if scheme.is_fixed_step() {
            assert_eq!(r.state.t, r.steps as f64 * 1e-3, "{topology} {scheme}");
        }
        // The ledger so far balances at the state reached (no damping or friction is lost).
        if scheme != Scheme::Euler {
            assert!(
                r.energy.balance_error < 1e-6,
                "{topology} {scheme}: {:?}",
                r.energy
            );
        }
        // The state reached is the last sample.
        assert_eq!(*tr.t.last().unwrap(), r.state.t);
        assert_eq!(tr.x_at(tr.len() - 1), &r.state.x[..]);
    }
}

#[test]
fn a_token_that_is_never_set_changes_no_bit() {
    for (topology, gamma) in [
        (Topology::Ring, 0.9),
        (Topology::Rigid, 0.9),
        (Topology::Open, 0.0),
    ] {
        let m = model(topology, gamma);
        let feedback = PositiveFeedback::new(0.2).unwrap();
        let s = RunSettings {
            t_end: 30.0,
            ..RunSettings::default()
        };
        let (mut a, mut b) = (Trajectory::new(&m), Trajectory::new(&m));
        let plain = run(&m, &feedback, start(&m), s, &mut a).unwrap();
        let polled = run_cancellable(&m, &feedback, start(&m), s, &mut b, &Cancel::new()).unwrap();
        assert_eq!(format!("{plain:?}"), format!("{polled:?}"), "{topology}");
        assert_eq!(a, b, "{topology}");
    }
}

#[test]
fn a_cancelled_batch_reports_finished_bodies_and_cancels_the_rest() {
    // Bodies 0-2 have friction and stop at rest within a few time units; the others never rest.
    let models: Vec<Model> = (0..20)
        .map(|k| model(Topology::Ring, if k < 3 { 0.9 } else { 0.0 }))
        .collect();
    let refs: Vec<&Model> = models.iter().collect();
    let pull = Prescribed::new(|t: f64, u: &mut [f64]| u.fill(0.01 * t.sin().max(0.0)));
    let controllers: Vec<&dyn Controller> = (0..20)
        .map(|k| {
            if k == 4 {
                &pull as &dyn Controller
            } else {
                &Passive
            }
        })
        .collect();
    let states: Vec<State> = models.iter().map(start).collect();
    let settings = RunSettings {
        stop_at_rest: true,
        ..endless(Scheme::Symplectic)
    };
    let results =
        run_batch_cancellable(&refs, &controllers, &states, settings, &cancel_soon()).unwrap();
    for (k, r) in results.iter().enumerate() {
        if k < 3 {
            assert_eq!(r.termination, Termination::AtRest, "body {k}");
        } else {
            assert_eq!(r.termination, Termination::Cancelled, "body {k}");
            assert_eq!(r.state.t, r.steps as f64 * 1e-3, "body {k}");
        }
    }
    // Bodies still waiting for a lane when the token was set never started.
    assert!(
        results
            .iter()
            .any(|r| r.steps == 0 && r.state == states[19])
    );

    // A token set before the start: nothing runs.
    let cancel = Cancel::new();
    cancel.cancel();
    let results = run_batch_cancellable(&refs, &controllers, &states, settings, &cancel).unwrap();
    for (r, s) in results.iter().zip(&states) {
        assert_eq!(r.termination, Termination::Cancelled);
        assert!(r.steps <= 4096);
        if r.steps == 0 {
            assert_eq!(&r.state, s);
        }
    }
}

#[test]
fn settings_that_do_not_fit_the_run_are_refused_by_name() {
    let cases = [
        (
            RunSettings {
                dt: 2.0,
                t_end: 1.0,
                ..RunSettings::default()
            },
            "run.dt = 2 is not allowed: must lie in (0, run.t_end = 1]",
        ),
        (
            RunSettings {
                dt: 0.1,
                t_end: 1.0,
                record_every: 11,
                ..RunSettings::default()
            },
            "run.record_every = 11 is not allowed: must lie in [1, 10]",
        ),
        (
            RunSettings {
                dt: 0.0,
                ..RunSettings::default()
            },
            "run.dt = 0 is not allowed",
        ),
    ];
    for (s, expected) in cases {
        let err = s.validate().unwrap_err().to_string();
        assert!(
            err.starts_with(expected),
            "`{err}` should start with `{expected}`"
        );
    }
    // The whole run as one stride is allowed.
    RunSettings {
        dt: 0.1,
        t_end: 1.0,
        record_every: 10,
        ..RunSettings::default()
    }
    .validate()
    .unwrap();
}

#[test]
fn the_batch_validates_like_run() {
    let m = model(Topology::Ring, 0.9);
    let refs = [&m];
    let controllers: [&dyn Controller; 1] = [&Passive];
    let states = [start(&m)];
    for dt in [0.0, -1e-3, f64::NAN, 100.0] {
        let s = RunSettings {
            dt,
            ..RunSettings::default()
        };
        let err = run_batch(&refs, &controllers, &states, s).unwrap_err();
        assert_eq!(
            err,
            BatchError::Settings(s.validate().unwrap_err()),
            "dt = {dt}"
        );
        assert!(err.to_string().starts_with("run.dt = "), "{err}");
    }
    let short = State {
        t: 0.0,
        x: vec![0.0; 10],
        v: vec![0.0; 11],
        memory: vec![],
    };
    let err = run_batch(&refs, &controllers, &[short], RunSettings::default()).unwrap_err();
    assert!(
        matches!(err, BatchError::InitialState { index: 0, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("initial.x"), "{err}");
}

/// Feedback without saturation at a gain that makes the amplitude grow until it overflows.
fn diverging() -> (Model, PositiveFeedback) {
    (
        model(Topology::Ring, 0.0),
        PositiveFeedback::new(8.0).unwrap(),
    )
}

#[test]
fn a_divergence_is_dated_by_the_first_state_that_is_not_finite() {
    let (m, feedback) = diverging();
    for scheme in Scheme::ALL {
        let s = RunSettings {
            scheme,
            t_end: 1e4,
            record_every: 100,
            ..RunSettings::default()
        };
        let mut tr = Trajectory::new(&m);
        let r = run(&m, &feedback, start(&m), s, &mut tr).unwrap();
        let d = r
            .divergence()
            .unwrap_or_else(|| panic!("{scheme}: {r:?}"))
            .clone();
        assert!(r.state.x.iter().chain(&r.state.v).all(|z| z.is_finite()));
        assert!(d.t > r.state.t, "{scheme}: {d:?} at {}", r.state.t);
        if scheme.is_fixed_step() {
            assert_eq!(d.t, (r.steps + 1) as f64 * 1e-3, "{scheme}");
        }
        // The trajectory ends with the last finite state, once.
        assert_eq!(*tr.t.last().unwrap(), r.state.t, "{scheme}");
        assert_eq!(tr.x_at(tr.len() - 1), &r.state.x[..], "{scheme}");
        assert!(tr.t.windows(2).all(|w| w[0] < w[1]), "{scheme}");
        if scheme.is_fixed_step() {
            let b = run_batch(&[&m], &[&feedback as &dyn Controller], &[start(&m)], s).unwrap();
            assert_eq!(b[0].divergence(), Some(&d), "{scheme}");
        }
    }
}

/// Something a front end keeps: it owns its run.
struct Job {
    simulation: Simulation<'static>,
}

fn assert_static_send<T: Send + 'static>(_: &T) {}

#[test]
fn an_owning_simulation_steps_to_the_same_bits_as_run() {
    let m = model(Topology::Ring, 0.9);
    let s = RunSettings {
        t_end: 20.0,
        ..RunSettings::default()
    };
    let feedback = PositiveFeedback::new(0.2).unwrap();
    let expected = run(&m, &feedback, start(&m), s, &mut NoRecord).unwrap();
    let mut job = Job {
        simulation: Simulation::owning(m.clone(), Box::new(feedback), start(&m), s).unwrap(),
    };
    assert_static_send(&job);
    // Stepped to uneven targets from another thread.
    let job = thread::spawn(move || {
        let mut t = 0.0;
        while !job.simulation.is_finished() {
            t += 0.37;
            job.simulation.advance_to(t);
            assert!(job.simulation.state().t <= t + 1e-9);
        }
        job
    })
    .join()
    .unwrap();
    assert_eq!(job.simulation.termination(), Some(&Termination::Completed));
    let result = job.simulation.finish();
    assert_eq!(format!("{result:?}"), format!("{expected:?}"));
}

#[test]
fn the_caller_may_choose_the_integrator() {
    let m = model(Topology::Ring, 0.9);
    let s = RunSettings {
        t_end: 10.0,
        ..RunSettings::default()
    };
    let euler = run(
        &m,
        &Passive,
        start(&m),
        RunSettings {
            scheme: Scheme::Euler,
            ..s
        },
        &mut NoRecord,
    )
    .unwrap();
    let integrator = FixedStep::new(Scheme::Euler, &m, s.dt).unwrap();
    let sim = Simulation::owning(m.clone(), Box::new(Passive), start(&m), s)
        .unwrap()
        .with_integrator(Box::new(integrator));
    assert_eq!(sim.integrator().scheme(), Scheme::Euler);
    let chosen = sim.run(&mut NoRecord);
    assert_eq!(format!("{chosen:?}"), format!("{euler:?}"));
}
