//! Controllers with memory (the contract in `control.rs`): advanced once per step taken, never
//! by sampling; the batch runs them on the one-body path; the exact scheme refuses them.

mod common;
use common::*;
use larvamech::batch::run_batch;
use larvamech::*;

#[path = "../examples/phase_oscillators.rs"]
#[allow(dead_code)]
mod phase_oscillators;

/// Counts the steps it is advanced over in `memory[0]`, and the time it has been advanced to in
/// `memory[1]`; pulls every muscle a little while the count is odd.
struct Counter;

impl Controller for Counter {
    fn memory_len(&self, _: &Model) -> usize {
        2
    }
    fn initial_memory(&self, _: &Model, memory: &mut [f64]) {
        memory[1] = -1.0;
    }
    fn tensions(&self, _: &Model, _: f64, _: &[f64], _: &[f64], memory: &[f64], u: &mut [f64]) {
        u.fill(if memory[0] % 2.0 == 1.0 { 0.05 } else { 0.0 });
    }
    fn advance(&self, _: &Model, t: f64, dt: f64, _: &[f64], _: &[f64], memory: &mut [f64]) {
        memory[0] += 1.0;
        memory[1] = t + dt;
    }
}

fn model() -> Model {
    Model::new(params(
        11,
        Topology::Rigid,
        vec![],
        paper_friction(0.4),
        0.0,
    ))
    .unwrap()
}

fn start(m: &Model) -> State {
    let mut x = head_compressed(11, 1.0);
    x[0] = x[10];
    State::new(m, x, vec![0.0; 11]).unwrap()
}

#[test]
fn memory_is_advanced_once_per_step_and_never_by_sampling() {
    let m = model();
    for record_every in [1, 7, 1000] {
        for scheme in Scheme::FIXED_STEP {
            let s = RunSettings {
                scheme,
                t_end: 3.0,
                record_every,
                ..RunSettings::default()
            };
            let mut tr = Trajectory::new(&m);
            let r = run(&m, &Counter, start(&m), s, &mut tr).unwrap();
            assert_eq!(r.steps, 3000);
            assert_eq!(r.state.memory, vec![3000.0, 2999.0 * 1e-3 + 1e-3]);
            // The same bits however often the run was sampled.
            let plain = run(
                &m,
                &Counter,
                start(&m),
                RunSettings {
                    record_every: 3000,
                    ..s
                },
                &mut NoRecord,
            )
            .unwrap();
            assert_eq!(
                format!("{r:?}"),
                format!("{plain:?}"),
                "every {record_every}, {scheme}"
            );
        }
    }
}

#[test]
fn a_step_not_taken_does_not_advance_the_memory() {
    // At rest from the start (no strain, and the counter's first command is 0): the run stops
    // before its first step, and the memory is where it began.
    let m = model();
    let s = RunSettings {
        stop_at_rest: true,
        ..RunSettings::default()
    };
    let r = run(&m, &Counter, State::at_rest(&m), s, &mut NoRecord).unwrap();
    assert_eq!(r.termination, Termination::AtRest);
    assert_eq!((r.steps, r.state.memory.clone()), (0, vec![0.0, -1.0]));
}

#[test]
fn a_run_may_start_from_a_memory_of_its_own_of_the_right_length() {
    let m = model();
    let s = RunSettings {
        t_end: 1.0,
        ..RunSettings::default()
    };
    let mut initial = start(&m);
    initial.memory = vec![10.0, 0.0];
    let r = run(&m, &Counter, initial.clone(), s, &mut NoRecord).unwrap();
    assert_eq!(r.state.memory[0], 1010.0);
    initial.memory = vec![1.0];
    let err = run(&m, &Counter, initial, s, &mut NoRecord).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("initial.memory = a list of 1 is not allowed"),
        "{err}"
    );
}

#[test]
fn the_batch_runs_controllers_with_memory_on_the_one_body_path() {
    let m = model();
    let s = RunSettings {
        t_end: 2.0,
        ..RunSettings::default()
    };
    let feedback = PositiveFeedback::new(0.2).unwrap();
    let controllers: [&dyn Controller; 3] = [&Counter, &feedback, &Counter];
    let b = run_batch(
        &[&m, &m, &m],
        &controllers,
        &[start(&m), start(&m), start(&m)],
        s,
    )
    .unwrap();
    for (k, c) in controllers.iter().enumerate() {
        let one = run(&m, *c, start(&m), s, &mut NoRecord).unwrap();
        assert_eq!(format!("{:?}", b[k]), format!("{one:?}"));
    }
    assert_eq!(b[0].state.memory[0], 2000.0);
}

#[test]
fn the_exact_scheme_refuses_a_controller_with_memory() {
    let m = model();
    let s = RunSettings {
        scheme: Scheme::Exact,
        ..RunSettings::default()
    };
    let err = run(&m, &Counter, start(&m), s, &mut NoRecord).unwrap_err();
    assert!(err.to_string().contains("piecewise-linear"), "{err}");
}

#[test]
fn the_phase_oscillator_chain_drives_a_forward_crawl() {
    use phase_oscillators::{CHAIN, crawl};
    let mut tr = Trajectory::new(&model());
    let r = crawl(CHAIN, 100.0, Some(&mut tr)).unwrap();
    assert_eq!(r.termination, Termination::Completed);
    // Forward, and steadily: the centre of mass gains in the second half as in the first.
    let com = |k: usize| tr.x_at(k).iter().sum::<f64>() / 11.0;
    let (first, mid, last) = (com(0), com(tr.len() / 2), com(tr.len() - 1));
    assert!(r.centre_of_mass_displacement > 1.0, "{r:?}");
    assert!(
        mid - first > 0.3 && last - mid > 0.3,
        "{first} {mid} {last}"
    );
    // The chain stays locked at its lag, the wave running from tail to head.
    for w in r.state.memory.windows(2) {
        assert!(
            (w[0] - w[1] - CHAIN.lag).abs() < 1e-9,
            "{:?}",
            r.state.memory
        );
    }
    // The clamp holds every tension in [0, d].
    assert!(tr.u.iter().all(|&u| (0.0..=CHAIN.peak).contains(&u)));
    assert!(r.energy.balance_error < 1e-2, "{:?}", r.energy);
}
