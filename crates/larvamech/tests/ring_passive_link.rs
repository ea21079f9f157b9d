//! `ring-passive-link`: the ring whose head–tail link is a spring-damper without a muscle
//! (docs/model.md §1).

mod common;
use common::*;
use larvamech::batch::run_batch;
use larvamech::*;

fn model(topology: Topology, d: f64) -> Model {
    let mut p = params(11, topology, vec![], paper_friction(0.4), 0.05);
    p.muscle_limit = d;
    Model::new(p).unwrap()
}

fn start(m: &Model) -> State {
    State::new(m, head_compressed(11, 2.0), vec![0.0; 11]).unwrap()
}

fn recorded(m: &Model, controller: &dyn Controller, scheme: Scheme) -> (RunResult, Trajectory) {
    let mut tr = Trajectory::new(m);
    let s = RunSettings {
        scheme,
        t_end: 20.0,
        record_every: 10,
        ..RunSettings::default()
    };
    let r = run(m, controller, start(m), s, &mut tr).unwrap();
    (r, tr)
}

#[test]
fn names_round_trip_and_the_link_is_a_segment() {
    let t: Topology = "ring-passive-link".parse().unwrap();
    assert_eq!(t, Topology::RingPassiveLink);
    assert_eq!(t.to_string(), "ring-passive-link");
    assert!(Topology::ALL.contains(&t));
    assert_eq!(t.segment_count(11), 11);
    assert_eq!(t.min_nodes(), 3);
    let err = "donut".parse::<Topology>().unwrap_err();
    assert!(err.contains("ring-passive-link"), "{err}");
    let (a, b) = (
        model(Topology::Ring, 0.1),
        model(Topology::RingPassiveLink, 0.1),
    );
    assert_eq!(a.stiffness_matrix(), b.stiffness_matrix());
    assert_eq!(normal_modes(&a), normal_modes(&b));
}

#[test]
fn passive_it_is_the_ring_to_the_bit_under_every_scheme() {
    for scheme in Scheme::ALL {
        let (ring, ring_tr) = recorded(&model(Topology::Ring, 0.1), &Passive, scheme);
        let (link, link_tr) = recorded(&model(Topology::RingPassiveLink, 0.1), &Passive, scheme);
        assert!(ring.movements() > 11, "{scheme}: the wave went round");
        assert_eq!(format!("{ring:?}"), format!("{link:?}"), "{scheme}");
        assert_eq!(ring_tr, link_tr, "{scheme}");
    }
}

#[test]
fn under_feedback_the_link_never_pulls_while_the_rings_does() {
    let feedback = PositiveFeedback::new(0.3).unwrap();
    let link_index = 10;
    for scheme in Scheme::ALL {
        let (_, ring) = recorded(&model(Topology::Ring, 0.1), &feedback, scheme);
        let (result, link) = recorded(&model(Topology::RingPassiveLink, 0.1), &feedback, scheme);
        let ring_pulls = (0..ring.len())
            .filter(|&k| ring.u_at(k)[link_index] > 0.0)
            .count();
        assert!(ring_pulls > 0, "{scheme}: the ring's link muscle pulls");
        for k in 0..link.len() {
            assert_eq!(link.u_at(k)[link_index], 0.0, "{scheme}, sample {k}");
        }
        // The other muscles still work, and the ledger still balances.
        assert!((0..link.len()).any(|k| link.u_at(k)[..link_index].iter().any(|&u| u > 0.0)));
        if scheme != Scheme::Euler {
            assert!(
                result.energy.balance_error < 1e-2,
                "{scheme}: {:?}",
                result.energy
            );
        }
    }
}

#[test]
fn a_prescribed_command_on_the_link_is_clamped_to_zero() {
    let m = model(Topology::RingPassiveLink, f64::INFINITY);
    let pull = Prescribed::new(|_t, u: &mut [f64]| u.fill(0.05));
    let (_, tr) = recorded(&m, &pull, Scheme::Symplectic);
    for k in 0..tr.len() {
        assert_eq!(tr.u_at(k)[10], 0.0);
        assert_eq!(tr.u_at(k)[3], 0.05);
    }
}

#[test]
fn the_batch_gives_the_one_body_bits() {
    let feedback = PositiveFeedback::new(0.25).unwrap();
    for stop_at_rest in [false, true] {
        let models: Vec<Model> = (0..11)
            .map(|k| model(Topology::RingPassiveLink, 0.05 + 0.01 * k as f64))
            .collect();
        let controllers: Vec<&dyn Controller> = (0..models.len())
            .map(|k| {
                if k % 3 == 0 {
                    &Passive as &dyn Controller
                } else {
                    &feedback
                }
            })
            .collect();
        let states: Vec<State> = models.iter().map(start).collect();
        let settings = RunSettings {
            t_end: 15.0,
            stop_at_rest,
            ..RunSettings::default()
        };
        let refs: Vec<&Model> = models.iter().collect();
        let batch = run_batch(&refs, &controllers, &states, settings).unwrap();
        for k in 0..models.len() {
            let one = run(
                &models[k],
                controllers[k],
                states[k].clone(),
                settings,
                &mut NoRecord,
            )
            .unwrap();
            assert_eq!(format!("{:?}", batch[k]), format!("{one:?}"), "body {k}");
        }
    }
}
