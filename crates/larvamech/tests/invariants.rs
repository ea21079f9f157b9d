//! Invariants of the model: the energy ledger, symmetries, constraints, determinism, and the
//! dimensional ↔ nondimensional conversion.

mod common;
use common::*;
use larvamech::*;
use proptest::prelude::*;

fn fig4a(gamma_fb: f64, topology: Topology) -> ModelParams {
    params(11, topology, vec![], paper_friction(gamma_fb), 0.0)
}

#[test]
fn ledger_balances_to_1e_4_in_a_passive_wave_with_symplectic_euler() {
    for gamma_fb in [0.9, 0.4] {
        for topology in Topology::ALL {
            let (result, _) = simulate(
                fig4a(gamma_fb, topology),
                &Passive,
                head_compressed(11, 2.0),
                vec![0.0; 11],
                settings(Scheme::Symplectic, 1e-3, 60.0),
            );
            let e = result.energy;
            assert!(
                e.balance_error < 1e-4,
                "gamma_fb={gamma_fb} {topology}: {e:?}"
            );
            assert!(e.friction > 0.0 && e.viscous == 0.0 && e.muscle_work == 0.0);
        }
    }
}

#[test]
fn forward_euler_gains_energy_where_symplectic_euler_does_not() {
    // Undamped and frictionless: the exact energy is constant. Forward Euler multiplies each
    // mode's energy by (1 + h²ω²) per step (docs/model.md §6).
    let p = params(11, Topology::Ring, vec![], FrictionParams::none(), 0.0);
    let run_with = |scheme| {
        simulate(
            p.clone(),
            &Passive,
            head_compressed(11, 2.0),
            vec![0.0; 11],
            settings(scheme, 1e-3, 60.0),
        )
        .0
    };
    let euler = run_with(Scheme::Euler).energy;
    let symplectic = run_with(Scheme::Symplectic).energy;
    assert!(
        euler.residual > 0.0 && euler.balance_error > 0.01,
        "{euler:?}"
    );
    assert!(
        symplectic.balance_error < 0.01 * euler.balance_error,
        "{symplectic:?} vs {euler:?}"
    );
}

#[test]
fn translation_leaves_the_motion_unchanged() {
    // Springs see only differences and friction only velocities: shifting every node by c
    // shifts the whole trajectory by c.
    let c = 3.25;
    for topology in Topology::ALL {
        let x = head_compressed(11, 2.0);
        let shifted: Vec<f64> = x.iter().map(|v| v + c).collect();
        let p = fig4a(0.4, topology);
        let s = settings(Scheme::Symplectic, 1e-3, 30.0);
        let (a, ta) = simulate(p.clone(), &Passive, x, vec![0.0; 11], s);
        let (b, tb) = simulate(p, &Passive, shifted, vec![0.0; 11], s);
        assert_eq!(a.movements_per_node, b.movements_per_node);
        // Rounding of x + c differs in the last bits, so compare to a tolerance.
        for (va, vb) in ta.v.iter().zip(&tb.v) {
            assert!((va - vb).abs() < 1e-9, "{topology}: velocity {va} != {vb}");
        }
        for (xa, xb) in ta.x.iter().zip(&tb.x) {
            assert!((xa + c - xb).abs() < 1e-9, "{topology}: {xa} + {c} != {xb}");
        }
    }
}

#[test]
fn symmetric_friction_makes_the_mirrored_run_the_mirror_image() {
    // With γ_fb = 1 the friction table is odd in (ẋ, F), so x → -x maps solutions to solutions.
    let mut p = fig4a(1.0, Topology::Ring);
    p.zeta = 0.1;
    let x = head_compressed(11, 2.0);
    let mirrored: Vec<f64> = x.iter().map(|v| -v).collect();
    let s = settings(Scheme::Symplectic, 1e-3, 30.0);
    let (a, ta) = simulate(
        p.clone(),
        &PositiveFeedback::new(0.0).unwrap(),
        x,
        vec![0.0; 11],
        s,
    );
    let (b, tb) = simulate(p, &Passive, mirrored, vec![0.0; 11], s);
    assert_eq!(a.movements_per_node, b.movements_per_node);
    assert!(a.movements() > 0);
    for (xa, xb) in ta.x.iter().zip(&tb.x) {
        assert_eq!(*xa, -*xb);
    }
    assert_eq!(
        a.centre_of_mass_displacement,
        -b.centre_of_mass_displacement
    );
}

#[test]
fn asymmetric_friction_moves_the_body_forward() {
    // The point of the denticles: with γ_fb < 1 the passive wave carries the body forward.
    let (result, _) = simulate(
        fig4a(0.4, Topology::Ring),
        &Passive,
        head_compressed(11, 2.0),
        vec![0.0; 11],
        settings(Scheme::Symplectic, 1e-3, 60.0),
    );
    // The initial compression itself moves the centre of mass by -2/11; the wave must undo that
    // and more.
    assert!(
        result.centre_of_mass_displacement > 0.0,
        "{}",
        result.centre_of_mass_displacement
    );
}

#[test]
fn rigid_head_and_tail_move_as_one() {
    let (result, traj) = simulate(
        fig4a(0.4, Topology::Rigid),
        &Passive,
        head_compressed(11, 2.0),
        vec![0.0; 11],
        settings(Scheme::Symplectic, 1e-3, 40.0),
    );
    for k in 0..traj.len() {
        let v = traj.v_at(k);
        assert_eq!(v[0], v[10], "t = {}", traj.t[k]);
        let x = traj.x_at(k);
        assert!(
            (x[10] - x[0] + 2.0).abs() < 1e-12,
            "the link's length changed"
        );
    }
    // Head and tail count separately (docs/model.md §5).
    assert_eq!(result.movements_per_node[0], result.movements_per_node[10]);
    assert!(result.movements_per_node[0] > 0);
}

#[test]
fn pinned_nodes_never_move() {
    let mut p = fig4a(0.4, Topology::Ring);
    p.body.pinned = vec![0, 4];
    let (result, traj) = simulate(
        p,
        &Passive,
        head_compressed(11, 2.0),
        vec![0.0; 11],
        settings(Scheme::Euler, 1e-3, 20.0),
    );
    for k in 0..traj.len() {
        assert_eq!((traj.x_at(k)[0], traj.x_at(k)[4]), (0.0, 0.0));
    }
    assert_eq!(
        (result.movements_per_node[0], result.movements_per_node[4]),
        (0, 0)
    );
}

#[test]
fn saturated_feedback_tensions_stay_in_0_d_and_do_positive_work() {
    let mut p = fig4a(0.9, Topology::Ring);
    p.muscle_limit = 0.1;
    let (result, traj) = simulate(
        p,
        &PositiveFeedback::new(0.3).unwrap(),
        head_compressed(11, 2.0),
        vec![0.0; 11],
        settings(Scheme::Symplectic, 1e-3, 40.0),
    );
    assert!(traj.u.iter().all(|&u| (0.0..=0.1).contains(&u)));
    assert!(traj.u.contains(&0.1), "the limit is reached");
    assert!(result.energy.muscle_work > 0.0);
    assert!(result.energy.balance_error < 1e-3, "{:?}", result.energy);
}

#[test]
fn unbounded_high_gain_feedback_diverges_and_says_when() {
    // β - 2ζ > 0 is negative damping; with β = 3 and no saturation the amplitude grows
    // like e^{(β/2) ω² t} until it overflows.
    let (result, traj) = simulate(
        fig4a(0.9, Topology::Ring),
        &PositiveFeedback::new(3.0).unwrap(),
        head_compressed(11, 2.0),
        vec![0.0; 11],
        settings(Scheme::Symplectic, 1e-3, 1000.0),
    );
    let d = result.divergence().expect("diverges").clone();
    assert!(d.t > 0.0 && d.t < 1000.0);
    assert!(
        result
            .state
            .x
            .iter()
            .chain(&result.state.v)
            .all(|z| z.is_finite())
    );
    // Dated by the first state that is not finite, one step after the last finite one, which
    // the run keeps and the trajectory ends with.
    assert_eq!(d.t, (result.steps + 1) as f64 * 1e-3);
    assert_eq!(result.state.t, result.steps as f64 * 1e-3);
    assert_eq!(*traj.t.last().unwrap(), result.state.t);
    assert!(d.to_string().contains(&format!("t = {}", d.t)));
}

#[test]
fn the_same_run_gives_the_same_bits() {
    let go = || {
        let mut p = fig4a(0.4, Topology::Ring);
        p.drives = vec![Drive {
            nodes: vec![0],
            amplitude: 0.5,
            omega: 1.08,
            phase: 0.3,
        }];
        simulate(
            p,
            &PositiveFeedback::new(0.1).unwrap(),
            head_compressed(11, 2.0),
            vec![0.0; 11],
            settings(Scheme::Euler, 1e-3, 20.0),
        )
    };
    let (a, ta) = go();
    let (b, tb) = go();
    assert!(a == b, "results differ");
    assert!(ta == tb, "trajectories differ");
}

#[test]
fn stop_at_rest_ends_the_run_when_every_node_is_stuck() {
    let s = RunSettings {
        stop_at_rest: true,
        ..settings(Scheme::Symplectic, 1e-3, 200.0)
    };
    let (result, _) = simulate(
        fig4a(0.4, Topology::Ring),
        &Passive,
        head_compressed(11, 2.0),
        vec![0.0; 11],
        s,
    );
    assert_eq!(result.termination, Termination::AtRest);
    assert_eq!(result.rest_time, Some(result.state.t));
    assert!(result.state.v.iter().all(|&v| v == 0.0));
    // Continuing past rest changes nothing.
    let (longer, _) = simulate(
        fig4a(0.4, Topology::Ring),
        &Passive,
        head_compressed(11, 2.0),
        vec![0.0; 11],
        settings(Scheme::Symplectic, 1e-3, result.state.t + 20.0),
    );
    assert_eq!(longer.rest_time, result.rest_time);
    assert_eq!(longer.state.x, result.state.x);
    assert_eq!(longer.movements_per_node, result.movements_per_node);
}

#[test]
fn prescribed_tensions_act_as_given() {
    // A constant tension u on the only segment of a pinned-tail spring moves the equilibrium
    // to x = -u (the muscle pulls the free head node backward).
    let p = params(2, Topology::Open, vec![0], FrictionParams::none(), 1.0);
    let tension = 0.25;
    let (result, _) = simulate(
        p,
        &Prescribed::new(move |_, u: &mut [f64]| u.fill(tension)),
        vec![0.0; 2],
        vec![0.0; 2],
        settings(Scheme::Symplectic, 1e-3, 40.0),
    );
    assert!(
        (result.state.x[1] + tension).abs() < 1e-6,
        "{}",
        result.state.x[1]
    );
    // Its work: ∫ -u ẋ dt = u², of which half is stored and half dissipated by the damper.
    assert!((result.energy.muscle_work - tension * tension).abs() < 1e-3);
}

#[test]
fn dimensional_parameters_round_trip() {
    let dim = DimensionalParams {
        m: 2.0e-6,
        k: 3.5e-2,
        eta: 1.2e-4,
        mu: 0.7,
        g: 9.81,
        b: 4.0e-5,
        mu_fb: 0.4,
        mu_ks: 0.1,
        d: 8.0e-6,
    };
    let nd = dim.to_nondimensional().unwrap();
    assert!((nd.zeta - 1.2e-4 / (2.0 * (3.5e-2_f64 * 2.0e-6).sqrt())).abs() < 1e-15);
    assert!((nd.friction.gamma - 0.7 * 2.0e-6 * 9.81 / 4.0e-5).abs() < 1e-15);
    assert!((nd.muscle_limit - 0.2).abs() < 1e-15);
    let back = DimensionalParams::from_nondimensional(&nd, dim.scales()).unwrap();
    for (a, b) in [
        (back.eta, dim.eta),
        (back.mu, dim.mu),
        (back.d, dim.d),
        (back.mu_fb, dim.mu_fb),
        (back.mu_ks, dim.mu_ks),
    ] {
        assert!((a - b).abs() <= 1e-14 * b.abs(), "{a} vs {b}");
    }
    let err = DimensionalParams { k: -1.0, ..dim }
        .to_nondimensional()
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "dimensional.k = -1 is not allowed: must be finite and > 0"
    );
}

#[test]
fn bad_states_and_settings_are_refused_by_name() {
    let model = Model::new(fig4a(0.4, Topology::Rigid)).unwrap();
    let msg = |r: Result<State, ParamError>| r.unwrap_err().to_string();
    assert_eq!(
        msg(State::new(&model, vec![0.0; 10], vec![0.0; 11])),
        "initial.x = a list of 10 is not allowed: must list 11 values, one per node"
    );
    assert!(
        msg(State::new(&model, vec![f64::NAN; 11], vec![0.0; 11]))
            .starts_with("initial.x[0] = NaN")
    );
    let mut v = vec![0.0; 11];
    v[10] = 0.5;
    assert!(
        msg(State::new(&model, vec![0.0; 11], v))
            .contains("the rigid topology moves head and tail as one body")
    );
    let pinned = Model::new(params(5, Topology::Open, vec![2], paper_friction(0.4), 0.0)).unwrap();
    assert!(
        msg(State::new(
            &pinned,
            vec![0.0; 5],
            vec![0.0, 0.0, 1.0, 0.0, 0.0]
        ))
        .contains("node 2 is pinned")
    );
    for (s, expected) in [
        (
            RunSettings {
                dt: 0.0,
                ..RunSettings::default()
            },
            "run.dt = 0",
        ),
        (
            RunSettings {
                dt: -1e-3,
                ..RunSettings::default()
            },
            "run.dt = -0.001",
        ),
        (
            RunSettings {
                t_end: 0.0,
                ..RunSettings::default()
            },
            "run.t_end = 0",
        ),
        (
            RunSettings {
                t_end: f64::INFINITY,
                ..RunSettings::default()
            },
            "run.t_end = inf",
        ),
        (
            RunSettings {
                record_every: 0,
                ..RunSettings::default()
            },
            "run.record_every = 0",
        ),
    ] {
        let err = s.validate().unwrap_err().to_string();
        assert!(err.starts_with(expected), "{err}");
    }
    assert!(
        PositiveFeedback::new(-0.1)
            .unwrap_err()
            .to_string()
            .starts_with("control.beta = -0.1")
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Whatever the parameters, a passive run's ledger balances and no resting node is dragged
    /// by a force its static band holds.
    #[test]
    fn passive_runs_balance_their_ledger(
        zeta in 0.0..1.0f64,
        gamma in 0.0..1.5f64,
        gamma_fb in 0.2..1.0f64,
        gamma_ks in 0.0..1.0f64,
        compression in 0.5..3.0f64,
        topology in prop::sample::select(Topology::ALL.to_vec()),
    ) {
        let p = params(11, topology, vec![], FrictionParams { gamma, gamma_fb, gamma_ks }, zeta);
        let (result, _) = simulate(p, &Passive, head_compressed(11, compression), vec![0.0; 11], settings(Scheme::Symplectic, 1e-3, 20.0));
        prop_assert!(result.energy.balance_error < 5e-3, "{:?}", result.energy);
        prop_assert!(result.energy.friction >= -1e-12 && result.energy.viscous >= -1e-12);
    }
}

/// A controller written by a user: a travelling wave of activation, head-ward.
struct TravellingWave {
    amplitude: f64,
    omega: f64,
    phase_lag: f64,
}

impl Controller for TravellingWave {
    fn tensions(&self, _: &Model, t: f64, _: &[f64], _: &[f64], _: &[f64], u: &mut [f64]) {
        for (j, uj) in u.iter_mut().enumerate() {
            *uj = self.amplitude * (self.omega * t - self.phase_lag * j as f64).sin();
        }
    }
}

#[test]
fn user_written_controllers_plug_in_and_are_clamped() {
    let mut p = fig4a(0.4, Topology::Ring);
    // Tensions up to 1.2 pull neighbouring nodes apart by more than the static band [-0.9, 0.36].
    p.muscle_limit = 1.2;
    let wave = TravellingWave {
        amplitude: 1.5,
        omega: 1.0,
        phase_lag: 0.6,
    };
    let (result, traj) = simulate(
        p,
        &wave,
        vec![0.0; 11],
        vec![0.0; 11],
        settings(Scheme::Symplectic, 1e-3, 30.0),
    );
    for k in (0..traj.len()).step_by(97) {
        for (j, &u) in traj.u_at(k).iter().enumerate() {
            let raw = 1.5 * (traj.t[k] - 0.6 * j as f64).sin();
            assert_eq!(u, raw.clamp(0.0, 1.2));
        }
    }
    assert!(
        result.movements() > 0,
        "the wave of activation moves the body"
    );
    assert!(result.energy.muscle_work > 0.0);
    assert!(result.energy.balance_error < 1e-2, "{:?}", result.energy);
}
