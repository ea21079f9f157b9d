//! The exact scheme against closed-form solutions, invariants, and the fixed-step schemes it is
//! the limit of (docs/model.md §4).

mod common;
use common::*;
use larvamech::*;
use std::f64::consts::PI;

fn exact(t_end: f64) -> RunSettings {
    RunSettings {
        scheme: Scheme::Exact,
        dt: 1e-2,
        t_end,
        record_every: 1,
        ..RunSettings::default()
    }
}

/// One node on a spring-damper to a pinned node (docs/model.md §6, the single segment of Fig. 3):
/// `ẍ = -x - 2ζẋ + G`.
fn single_spring(friction: FrictionParams, zeta: f64) -> ModelParams {
    params(2, Topology::Open, vec![0], friction, zeta)
}

#[test]
fn single_segment_inside_its_band_never_moves() {
    let fr = paper_friction(0.4);
    // The band is -γ ≤ F = -x ≤ γ_fb γ, i.e. -γ_fb γ ≤ x ≤ γ: both edges and the middle hold.
    for x0 in [-0.36, 0.0, 0.5, 0.9] {
        let (result, traj) = simulate(
            single_spring(fr, 0.25),
            &Passive,
            vec![0.0, x0],
            vec![0.0, 0.0],
            exact(10.0),
        );
        assert_eq!(result.movements(), 0, "x0 = {x0}");
        assert_eq!(result.events, 0);
        assert_eq!(result.rest_time, Some(0.0));
        assert!(traj.x.chunks(2).all(|x| x[1] == x0));
    }
}

#[test]
fn single_segment_outside_its_band_stops_where_and_when_the_closed_form_says() {
    // From rest at x0 > γ the node slides back towards x_e = γ_ks γ and stops after half a damped
    // period, at x_e - (x0 - x_e) e^{-ζπ/ω_d}; beyond -γ_fb γ it breaks away forward, slides
    // towards -γ_fb γ_ks γ for another half period and stops inside the band.
    let fr = paper_friction(0.4);
    let (g, gfb, gks) = (fr.gamma, fr.gamma_fb, fr.gamma_ks);
    for zeta in [0.0f64, 0.25, 0.6] {
        let wd = (1.0 - zeta * zeta).sqrt();
        let half = PI / wd;
        let decay = (-zeta * half).exp();
        let x0 = 1.5;
        let xe1 = gks * g;
        // Each half period ends at rest; outside the band the node sets off the other way,
        // towards the equilibrium of the other kinetic friction.
        let mut expected = Vec::new();
        let (mut x, mut t) = (x0, 0.0);
        while !(-gfb * g <= x && x <= g) {
            let xe = if x > g { gks * g } else { -gfb * gks * g };
            x = xe - (x - xe) * decay;
            t += half;
            expected.push((t, x));
        }
        let (t_stop, x_stop) = *expected.last().unwrap();

        let (result, traj) = simulate(
            single_spring(fr, zeta),
            &Passive,
            vec![0.0, x0],
            vec![0.0, 0.0],
            RunSettings {
                stop_at_rest: true,
                ..exact(20.0)
            },
        );
        assert_eq!(result.termination, Termination::AtRest, "zeta {zeta}");
        assert_eq!(result.movements(), expected.len() as u64);
        let rest = result.rest_time.unwrap();
        assert!(
            (rest - t_stop).abs() < 1e-12,
            "zeta {zeta}: stop at {rest}, not {t_stop}"
        );
        assert!(
            (result.state.x[1] - x_stop).abs() < 1e-12,
            "zeta {zeta}: stops at {}, not {x_stop}",
            result.state.x[1]
        );
        assert_eq!(result.state.v[1], 0.0);
        // The samples in between follow the closed form of the first half period.
        for k in 0..traj.len() {
            let t = traj.t[k];
            if t < half {
                let x = xe1
                    + (x0 - xe1)
                        * (-zeta * t).exp()
                        * ((wd * t).cos() + zeta / wd * (wd * t).sin());
                assert!((traj.x_at(k)[1] - x).abs() < 1e-12, "t {t}");
            }
        }
        assert!(result.energy.balance_error < 1e-12, "{:?}", result.energy);
    }
}

#[test]
fn sliding_block_stops_at_v0_squared_over_twice_the_kinetic_friction() {
    // A ring translating rigidly feels no spring or damper: every node decelerates by kinetic
    // friction alone and all stop together, one simultaneous event of N nodes.
    let fr = paper_friction(0.4);
    for v0 in [1.0f64, -0.5] {
        let kinetic = if v0 > 0.0 {
            fr.gamma_fb * fr.gamma_ks * fr.gamma
        } else {
            fr.gamma_ks * fr.gamma
        };
        let (result, _) = simulate(
            params(11, Topology::Ring, vec![], fr, 0.3),
            &Passive,
            vec![0.0; 11],
            vec![v0; 11],
            RunSettings {
                stop_at_rest: true,
                ..exact(60.0)
            },
        );
        let t_stop = v0.abs() / kinetic;
        let distance = v0 * v0.abs() / (2.0 * kinetic);
        assert_eq!(result.termination, Termination::AtRest);
        assert!((result.rest_time.unwrap() - t_stop).abs() < 1e-12);
        for &x in &result.state.x {
            assert!((x - distance).abs() < 1e-12, "{x} vs {distance}");
        }
        assert_eq!(result.movements(), 11);
        assert_eq!(result.events, 11);
        assert!(result.energy.balance_error < 1e-13);
    }
}

#[test]
fn frictionless_driven_ring_settles_on_its_steady_state_response() {
    // ẍ = -D2 x - 2ζ D2 ẋ + F cos(ωt) e_0. The strains s = A x see no zero mode; once transients
    // have decayed (rate ζλ_1 ≈ 0.16) they are Re(A X e^{iωt}) with
    // (D2 (1 + 2iζω) - ω²) X = F e_0 solved in the complement of the zero mode.
    use nalgebra::{Complex, DMatrix, DVector};
    let n = 11;
    let (zeta, force, omega) = (0.5, 0.3, 1.3);
    let mut p = params(n, Topology::Ring, vec![], FrictionParams::none(), zeta);
    p.drives = vec![Drive {
        nodes: vec![0],
        amplitude: force,
        omega,
        phase: 0.0,
    }];
    let model = Model::new(p.clone()).unwrap();
    let d2 = model.stiffness_matrix();
    let eig = d2.clone().symmetric_eigen();
    let mut x_amp = DVector::<Complex<f64>>::zeros(n);
    for k in 0..n {
        let lambda = eig.eigenvalues[k];
        if lambda.abs() < 1e-9 {
            continue;
        }
        let phi = eig.eigenvectors.column(k);
        let q = Complex::new(force * phi[0], 0.0)
            / Complex::new(lambda - omega * omega, 2.0 * zeta * omega * lambda);
        for i in 0..n {
            x_amp[i] += q * phi[i];
        }
    }
    let _: DMatrix<f64> = d2;
    let t_end = 160.0;
    let (result, _) = simulate(
        p,
        &Passive,
        vec![0.0; n],
        vec![0.0; n],
        RunSettings {
            record_every: 16_000,
            ..exact(t_end)
        },
    );
    let phase = Complex::new(0.0, omega * t_end).exp();
    for j in 0..n {
        let h = (j + 1) % n;
        let expected = ((x_amp[h] - x_amp[j]) * phase).re;
        let got = result.state.x[h] - result.state.x[j];
        assert!(
            (got - expected).abs() < 1e-9,
            "segment {j}: {got} vs {expected}"
        );
    }
    assert!(result.energy.balance_error < 1e-10, "{:?}", result.energy);
}

#[test]
fn passive_wave_balances_the_ledger_to_rounding() {
    for (topology, gamma_fb, zeta) in [
        (Topology::Ring, 0.9, 0.0),
        (Topology::Ring, 0.4, 0.25),
        (Topology::Rigid, 0.4, 0.5),
        (Topology::Open, 1.0, 0.1),
    ] {
        let (result, _) = simulate(
            params(11, topology, vec![], paper_friction(gamma_fb), zeta),
            &Passive,
            head_compressed(11, 2.0),
            vec![0.0; 11],
            RunSettings {
                stop_at_rest: true,
                ..exact(200.0)
            },
        );
        assert_eq!(result.termination, Termination::AtRest, "{topology}");
        assert!(
            result.energy.balance_error < 1e-10,
            "{topology} γ_fb {gamma_fb} ζ {zeta}: {:?}",
            result.energy
        );
        assert!(result.movements() > 0);
    }
}

/// Least-squares slope of log(error) against log(dt).
fn observed_order(dts: &[f64], errors: &[f64]) -> f64 {
    let xs: Vec<f64> = dts.iter().map(|d| d.ln()).collect();
    let ys: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
    let (mx, my) = (
        xs.iter().sum::<f64>() / xs.len() as f64,
        ys.iter().sum::<f64>() / ys.len() as f64,
    );
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

#[test]
fn fixed_step_schemes_converge_to_exact_at_first_order() {
    // A short stretch of the Fig. 4A wave, with three stick–slip events in it. Forward Euler's
    // error halves with every halving of dt. Semi-implicit Euler's is smaller, but a node stops
    // on the step grid, so each stop adds an error of up to one step whose size depends on where
    // the true stop falls between two steps: its ratios scatter about 2, and its observed order
    // over the range is 1.
    let p = params(11, Topology::Ring, vec![], paper_friction(0.9), 0.0);
    let x0 = head_compressed(11, 2.0);
    let t_end = 2.0;
    let (reference, _) = simulate(p.clone(), &Passive, x0.clone(), vec![0.0; 11], exact(t_end));
    assert!(reference.events >= 3);
    let dts = [1.6e-4, 8e-5, 4e-5, 2e-5, 1e-5];
    for scheme in Scheme::FIXED_STEP {
        let errors: Vec<f64> = dts
            .iter()
            .map(|&dt| {
                let (r, _) = simulate(
                    p.clone(),
                    &Passive,
                    x0.clone(),
                    vec![0.0; 11],
                    ends_only(settings(scheme, dt, t_end)),
                );
                assert_eq!(r.movements(), reference.movements(), "{scheme} dt {dt}");
                r.state
                    .x
                    .iter()
                    .zip(&reference.state.x)
                    .chain(r.state.v.iter().zip(&reference.state.v))
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        let order = observed_order(&dts, &errors);
        assert!(
            (0.9..1.1).contains(&order),
            "{scheme}: observed order {order} from errors {errors:?}"
        );
        if scheme == Scheme::Euler {
            for pair in errors.windows(2) {
                let ratio = pair[0] / pair[1];
                assert!((1.8..2.2).contains(&ratio), "euler: errors {errors:?}");
            }
        }
    }
}

/// Non-friction force on every node (docs/model.md §2) from a recorded sample.
fn forces(model: &Model, x: &[f64], v: &[f64], u: &[f64]) -> Vec<f64> {
    let mut f = vec![0.0; x.len()];
    for (j, seg) in model.segments().iter().enumerate() {
        let t =
            (x[seg.head] - x[seg.tail]) + 2.0 * model.zeta() * (v[seg.head] - v[seg.tail]) + u[j];
        f[seg.tail] += t;
        f[seg.head] -= t;
    }
    f
}

#[test]
fn exact_refuses_controllers_it_cannot_solve_exactly() {
    let model = Model::new(ModelParams::default()).unwrap();
    let wave = Prescribed::new(|t: f64, u: &mut [f64]| u.fill(t.sin()));
    let err = Simulation::new(&model, &wave, State::at_rest(&model), exact(1.0))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.starts_with("run.scheme = exact is not allowed"),
        "{err}"
    );
}

#[test]
fn the_event_limit_stops_a_run_with_a_count_instead_of_hanging() {
    let (result, _) = simulate(
        params(11, Topology::Ring, vec![], paper_friction(0.9), 0.0),
        &Passive,
        head_compressed(11, 2.0),
        vec![0.0; 11],
        RunSettings {
            max_events: 5,
            ..exact(40.0)
        },
    );
    match result.termination {
        Termination::TooManyEvents { t, events } => {
            assert!(events > 5 && t > 0.0 && t < 40.0, "{events} at {t}");
            assert_eq!(result.state.t, t);
        }
        other => panic!("{other:?}"),
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]

    /// Over random bodies, frictions (γ_ks = 1 included), drives, feedback and starts: the
    /// exact ledger balances to
    /// rounding, no resting node is held by more than its static band, and where the fixed-step
    /// count has converged (dt = 2e-5 and 1e-5 agree) the exact scheme counts the same
    /// movements.
    #[test]
    fn exact_runs_balance_respect_static_friction_and_count_movements(
        zeta in 0.0..0.6f64,
        gamma in 0.2..1.2f64,
        gamma_fb in 0.2..1.0f64,
        gamma_ks in proptest::prop_oneof![proptest::strategy::Just(1.0), 0.0..1.0f64],
        drive in proptest::option::of((0.1..1.5f64, 0.2..2.0f64)),
        beta in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0..0.4f64],
        limit in proptest::prop_oneof![proptest::strategy::Just(f64::INFINITY), 0.02..0.5f64],
        compression in 0.5..3.0f64,
        topology in proptest::sample::select(Topology::ALL.to_vec()),
    ) {
        let mut p = params(11, topology, vec![], FrictionParams { gamma, gamma_fb, gamma_ks }, zeta);
        p.muscle_limit = limit;
        if let Some((amplitude, omega)) = drive {
            p.drives = vec![Drive { nodes: vec![0], amplitude, omega, phase: 0.0 }];
        }
        let model = Model::new(p.clone()).unwrap();
        let controller = PositiveFeedback::new(beta).unwrap();
        let t_end = 4.0;
        let x0 = head_compressed(11, compression);
        let (result, traj) = simulate(p.clone(), &controller, x0.clone(), vec![0.0; 11], exact(t_end));
        proptest::prop_assert!(result.energy.balance_error < 1e-10, "{:?}", result.energy);
        let (low, high) = model.friction().static_band();
        for k in 0..traj.len() - 1 {
            let (x, v, u) = (traj.x_at(k), traj.v_at(k), traj.u_at(k));
            let (x_next, v_next) = (traj.x_at(k + 1), traj.v_at(k + 1));
            let mut f = forces(&model, x, v, u);
            for d in model.drives() {
                for &i in &d.nodes {
                    f[i] += d.force(traj.t[k]);
                }
            }
            for i in 0..11 {
                let fi = match model.rigid_pair() {
                    Some((a, b)) if i == a || i == b => 0.5 * (f[a] + f[b]),
                    _ => f[i],
                };
                // At rest and in place from one sample to the next: held, so inside the band.
                // (A node at rest at a sample may be breaking away at that instant, as at
                // t = 0, and may stop again before the next sample: with γ_ks = 1 a tail whose
                // force leaves the band by 4e-4 at t = 0 slides 2e-11 and is still by t = 0.01,
                // in the exact and the fixed-step schemes alike. Its position tells.)
                if v[i] == 0.0 && v_next[i] == 0.0 && x[i] == x_next[i] && !model.is_pinned(i) {
                    proptest::prop_assert!(
                        low - 1e-9 <= fi && fi <= high + 1e-9,
                        "t {}: node {i} at rest under {fi}, band [{low}, {high}]", traj.t[k]
                    );
                }
            }
        }
        let count = |dt| {
            simulate(p.clone(), &controller, x0.clone(), vec![0.0; 11], ends_only(settings(Scheme::Symplectic, dt, t_end))).0.movements()
        };
        let (coarse, fine) = (count(2e-5), count(1e-5));
        if coarse == fine {
            proptest::prop_assert_eq!(result.movements(), fine);
        }
    }
}

#[test]
fn driven_body_with_friction_balances_and_matches_symplectic() {
    // Fig. 5B's setting: F cos(ωt) on the tail of a body with friction, from rest. Stuck nodes
    // break away as the drive's force grows; the drive's work enters the ledger exactly.
    let mut p = params(11, Topology::Ring, vec![], paper_friction(0.4), 0.05);
    p.drives = vec![Drive {
        nodes: vec![0],
        amplitude: 1.0,
        omega: 0.6,
        phase: 0.3,
    }];
    let (result, _) = simulate(
        p.clone(),
        &Passive,
        vec![0.0; 11],
        vec![0.0; 11],
        exact(30.0),
    );
    assert!(result.energy.drive_work > 0.0);
    assert!(result.energy.balance_error < 1e-10, "{:?}", result.energy);
    let (fine, _) = simulate(
        p,
        &Passive,
        vec![0.0; 11],
        vec![0.0; 11],
        ends_only(settings(Scheme::Symplectic, 1e-5, 30.0)),
    );
    assert_eq!(result.movements(), fine.movements());
    for (a, b) in result.state.x.iter().zip(&fine.state.x) {
        assert!((a - b).abs() < 1e-3, "{a} vs {b}");
    }
}

#[test]
fn breakaway_with_equal_static_and_kinetic_friction_is_not_mistaken_for_a_stop() {
    // γ_ks = 1 (Fig. 3C): at breakaway the force exactly balances kinetic friction, so the
    // velocity starts with zero value and zero slope. The integrator must let the node go.
    let fr = FrictionParams {
        gamma: 0.9,
        gamma_fb: 0.4,
        gamma_ks: 1.0,
    };
    let (result, _) = simulate(
        params(11, Topology::Ring, vec![], fr, 0.0),
        &Passive,
        head_compressed(11, 2.0),
        vec![0.0; 11],
        RunSettings {
            stop_at_rest: true,
            ..exact(100.0)
        },
    );
    assert_eq!(result.termination, Termination::AtRest);
    assert!(result.movements() > 2);
    assert!(result.energy.balance_error < 1e-12, "{:?}", result.energy);
    let (fine, _) = simulate(
        params(11, Topology::Ring, vec![], fr, 0.0),
        &Passive,
        head_compressed(11, 2.0),
        vec![0.0; 11],
        RunSettings {
            stop_at_rest: true,
            ..ends_only(settings(Scheme::Symplectic, 1e-5, 100.0))
        },
    );
    assert_eq!(result.movements(), fine.movements());
    assert!((result.rest_time.unwrap() - fine.rest_time.unwrap()).abs() < 1e-3);
}

#[test]
fn pinned_nodes_and_exact_output_grid() {
    // Fig. 3's one boundary between two pinned neighbours, released outside its band, sampled
    // on the config's grid: samples land exactly on multiples of dt × record_every.
    let (result, traj) = simulate(
        params(3, Topology::Open, vec![0, 2], paper_friction(0.4), 0.25),
        &Passive,
        vec![0.0, 1.5, 0.0],
        vec![0.0; 3],
        RunSettings {
            dt: 0.01,
            record_every: 7,
            ..exact(10.0)
        },
    );
    for (k, &t) in traj.t.iter().enumerate() {
        assert_eq!(t, ((7 * k) as f64 * 0.01).min(10.0), "sample {k}");
        assert_eq!(traj.x_at(k)[0], 0.0);
        assert_eq!(traj.x_at(k)[2], 0.0);
    }
    // Stiffness 2, damping 4ζ: it slides back and turns after half a damped period π/ω_d,
    // ω_d = √(2 - 4ζ²) — beyond the band there (docs/model.md §6), so it sets off forward at once.
    let wd = (2.0 - 4.0 * 0.25f64 * 0.25).sqrt();
    let t_turn = PI / wd;
    assert!(result.movements() >= 2);
    let forward = traj
        .t
        .iter()
        .zip(traj.v.chunks(3))
        .find(|(_, v)| v[1] > 0.0)
        .map(|(t, _)| *t)
        .unwrap();
    assert!(
        forward > t_turn && forward <= t_turn + 0.07,
        "{forward} vs {t_turn}"
    );
}

#[test]
fn breakaway_against_damping_with_equal_static_and_kinetic_friction_does_not_chatter() {
    // Found by a random search: a stuck node reaches the backward edge of its band while
    // damping couples its force to its own motion. With γ_ks = 1 the breakaway starts with zero
    // acceleration, to within the force's rounding; that rounding must not be read as "heading
    // back", which would stick and release the node forever at one instant.
    let fr = FrictionParams {
        gamma: 0.7749426638302581,
        gamma_fb: 0.6964441828036919,
        gamma_ks: 1.0,
    };
    let x = vec![
        0.5364584257557233,
        0.2610728270398066,
        -1.2370403828747598,
        0.4207585231463903,
        0.5869643546015704,
        -1.0859342492990147,
        -1.2150981827586311,
        -1.0381330765740961,
        0.2955472542329637,
    ];
    let mut v = vec![0.0; 9];
    v[6] = -0.597637308655735;
    let (result, _) = simulate(
        params(9, Topology::Rigid, vec![], fr, 1.1358519791939914),
        &Passive,
        x,
        v,
        RunSettings {
            max_events: 10_000,
            record_every: 37,
            ..exact(20.0)
        },
    );
    assert!(
        !matches!(result.termination, Termination::TooManyEvents { .. }),
        "{:?} after {} events",
        result.termination,
        result.events
    );
    assert!(result.energy.balance_error < 1e-12);
}
