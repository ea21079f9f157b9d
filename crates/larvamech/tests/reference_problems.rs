//! The fixed-step schemes against problems whose solution is known in closed form.
//!
//! Every tolerance is stated in terms of the step `h`: both schemes are first order, so each
//! error bound is a small multiple of `h` times the problem's scale.

mod common;
use common::*;
use larvamech::*;
use std::f64::consts::PI;

/// `ẍ = -x - 2ζẋ` from `x = 1`, `ẋ = 0`.
fn spring_damper(zeta: f64, t: f64) -> f64 {
    if zeta < 1.0 {
        let wd = (1.0 - zeta * zeta).sqrt();
        (-zeta * t).exp() * ((wd * t).cos() + zeta / wd * (wd * t).sin())
    } else if zeta == 1.0 {
        (-t).exp() * (1.0 + t)
    } else {
        let s = (zeta * zeta - 1.0).sqrt();
        let (r1, r2) = (-zeta + s, -zeta - s);
        (r2 * (r1 * t).exp() - r1 * (r2 * t).exp()) / (r2 - r1)
    }
}

/// One node on a spring to a pinned node: an open chain of two nodes with node 0 pinned.
fn single_spring(friction: FrictionParams, zeta: f64) -> ModelParams {
    params(2, Topology::Open, vec![0], friction, zeta)
}

#[test]
fn spring_damper_follows_the_analytic_solution() {
    for scheme in Scheme::ALL {
        for zeta in [0.0, 0.1, 0.5, 1.0, 2.0] {
            let h = 1e-4;
            let (result, traj) = simulate(
                single_spring(FrictionParams::none(), zeta),
                &Passive,
                vec![0.0, 1.0],
                vec![0.0, 0.0],
                settings(scheme, h, 10.0),
            );
            assert_eq!(result.termination, Termination::Completed);
            let worst = (0..traj.len())
                .map(|k| (traj.x_at(k)[1] - spring_damper(zeta, traj.t[k])).abs())
                .fold(0.0, f64::max);
            // First order: the error of a unit-amplitude oscillation over ten time units is a
            // few h.
            assert!(
                worst < 20.0 * h,
                "{scheme} zeta={zeta}: worst error {worst}"
            );
        }
    }
}

/// Times of the local maxima of the free node's displacement, refined by a parabola through
/// the three samples around each.
fn peak_times(traj: &Trajectory) -> Vec<(f64, f64)> {
    let x: Vec<f64> = (0..traj.len()).map(|k| traj.x_at(k)[1]).collect();
    let h = traj.t[1] - traj.t[0];
    (1..x.len() - 1)
        .filter(|&k| x[k] > x[k - 1] && x[k] >= x[k + 1])
        .map(|k| {
            let (a, b, c) = (x[k - 1], x[k], x[k + 1]);
            let offset = 0.5 * (a - c) / (a - 2.0 * b + c);
            (traj.t[k] + offset * h, b - 0.25 * (a - c) * offset)
        })
        .collect()
}

#[test]
fn spring_damper_period_and_decay_match_the_damped_frequency() {
    for zeta in [0.0, 0.05, 0.2] {
        let h = 1e-4;
        let (_, traj) = simulate(
            single_spring(FrictionParams::none(), zeta),
            &Passive,
            vec![0.0, 1.0],
            vec![0.0, 0.0],
            settings(Scheme::Symplectic, h, 40.0),
        );
        let peaks = peak_times(&traj);
        assert!(peaks.len() >= 5, "{} peaks", peaks.len());
        let wd = (1.0 - zeta * zeta).sqrt();
        let period = 2.0 * PI / wd;
        for pair in peaks.windows(2) {
            let measured = pair[1].0 - pair[0].0;
            assert!(
                (measured - period).abs() < 10.0 * h,
                "zeta={zeta}: period {measured} vs {period}"
            );
            let ratio = pair[1].1 / pair[0].1;
            let expected = (-zeta * period).exp();
            assert!(
                (ratio - expected).abs() < 10.0 * h,
                "zeta={zeta}: decay {ratio} vs {expected}"
            );
        }
    }
}

#[test]
fn driven_spring_follows_the_forced_response() {
    // ẍ + x = F cos(ωt) from rest: x = F/(1-ω²) (cos ωt - cos t).
    let (amplitude, omega) = (0.7, 0.6);
    let mut p = single_spring(FrictionParams::none(), 0.0);
    p.drives = vec![Drive {
        nodes: vec![1],
        amplitude,
        omega,
        phase: 0.0,
    }];
    let h = 1e-4;
    let (result, traj) = simulate(
        p,
        &Passive,
        vec![0.0; 2],
        vec![0.0; 2],
        settings(Scheme::Symplectic, h, 20.0),
    );
    let worst = (0..traj.len())
        .map(|k| {
            let t = traj.t[k];
            let exact = amplitude / (1.0 - omega * omega) * ((omega * t).cos() - t.cos());
            (traj.x_at(k)[1] - exact).abs()
        })
        .fold(0.0, f64::max);
    assert!(worst < 20.0 * h, "worst error {worst}");
    // No loss anywhere: what the drive put in is what the body holds.
    assert!(result.energy.balance_error < 1e-3, "{:?}", result.energy);
}

#[test]
fn uniformly_sliding_body_stops_at_v0_squared_over_2a() {
    let friction = FrictionParams {
        gamma: 0.9,
        gamma_fb: 0.4,
        gamma_ks: 0.1,
    };
    for topology in Topology::ALL {
        for v0 in [1.0_f64, -1.0, 0.3] {
            let n = 5;
            // All nodes move together, so no segment is ever strained: each node is a block
            // decelerated by kinetic friction alone.
            let decel = if v0 > 0.0 { 0.9 * 0.4 * 0.1 } else { 0.9 * 0.1 };
            let distance = v0 * v0.abs() / (2.0 * decel);
            let stop_time = v0.abs() / decel;
            let h = 1e-3;
            let (result, _) = simulate(
                params(n, topology, vec![], friction, 0.3),
                &Passive,
                vec![0.0; n],
                vec![v0; n],
                RunSettings {
                    stop_at_rest: true,
                    ..settings(Scheme::Symplectic, h, 100.0)
                },
            );
            assert_eq!(
                result.termination,
                Termination::AtRest,
                "{topology} v0={v0}"
            );
            for &x in &result.state.x {
                assert!(
                    (x - distance).abs() < 2.0 * v0.abs() * h,
                    "{topology} v0={v0}: {x} vs {distance}"
                );
            }
            let rest = result.rest_time.expect("at rest");
            assert!(
                (rest - stop_time).abs() <= 1.5 * h,
                "{topology} v0={v0}: rest at {rest} vs {stop_time}"
            );
            assert_eq!(result.movements_per_node, vec![1; n]);
            // All the kinetic energy went into friction.
            assert!(result.energy.balance_error < 1e-12, "{:?}", result.energy);
        }
    }
}

/// Releases the single spring's free node at `x1` and says whether it ever moved.
fn moves_from(p: ModelParams, x: Vec<f64>) -> bool {
    let (result, _) = simulate(
        p,
        &Passive,
        x.clone(),
        vec![0.0; x.len()],
        settings(Scheme::Symplectic, 1e-3, 5.0),
    );
    result.movements() > 0
}

#[test]
fn node_inside_its_static_band_stays_and_outside_it_slides() {
    let friction = FrictionParams {
        gamma: 0.9,
        gamma_fb: 0.4,
        gamma_ks: 0.1,
    };
    let (lower, upper) = (-0.4 * 0.9, 0.9);
    let eps = 1e-9;
    // One spring to a fixed point: band -γ_fb γ ≤ x ≤ γ (docs/model.md §6).
    let p = single_spring(friction, 0.25);
    for (x1, moves) in [
        (upper - eps, false),
        (upper, false),
        (upper + eps, true),
        (lower + eps, false),
        (lower, false),
        (lower - eps, true),
    ] {
        assert_eq!(
            moves_from(p.clone(), vec![0.0, x1]),
            moves,
            "single spring, x1 = {x1}"
        );
    }
    // A ring node with both neighbours pinned has stiffness 2: the band halves.
    let n = 11;
    let free = 5;
    let ring = params(
        n,
        Topology::Ring,
        (0..n).filter(|&i| i != free).collect(),
        friction,
        0.25,
    );
    for (x5, moves) in [
        (upper / 2.0 - eps, false),
        (upper / 2.0 + eps, true),
        (lower / 2.0 + eps, false),
        (lower / 2.0 - eps, true),
    ] {
        let mut x = vec![0.0; n];
        x[free] = x5;
        assert_eq!(moves_from(ring.clone(), x), moves, "pinned ring, x5 = {x5}");
    }
}

#[test]
fn underdamped_release_stops_inside_the_band() {
    // ζ = 0.25: the node overshoots, its velocity reaches zero in finite time and, once inside the
    // band, static friction holds it there.
    let friction = FrictionParams {
        gamma: 0.9,
        gamma_fb: 0.4,
        gamma_ks: 0.1,
    };
    for start in [2.0, -2.0] {
        let (result, _) = simulate(
            single_spring(friction, 0.25),
            &Passive,
            vec![0.0, start],
            vec![0.0, 0.0],
            RunSettings {
                stop_at_rest: true,
                ..settings(Scheme::Symplectic, 1e-4, 100.0)
            },
        );
        assert_eq!(result.termination, Termination::AtRest, "start {start}");
        let x = result.state.x[1];
        assert!(
            (-0.4 * 0.9..=0.9).contains(&x),
            "start {start}: stopped at {x}"
        );
        assert!(result.energy.balance_error < 1e-3, "{:?}", result.energy);
    }
}

#[test]
fn overdamped_release_creeps_to_the_kinetic_friction_equilibrium() {
    // ζ = 2 from x = 2: sliding backward the node feels +γ_ks γ, so it tends to x* = γ_ks γ along
    // the slow root r = -ζ + √(ζ² - 1) and, its velocity never reaching zero, never sticks.
    let friction = FrictionParams {
        gamma: 0.9,
        gamma_fb: 0.4,
        gamma_ks: 0.1,
    };
    let (result, traj) = simulate(
        single_spring(friction, 2.0),
        &Passive,
        vec![0.0, 2.0],
        vec![0.0, 0.0],
        settings(Scheme::Symplectic, 1e-4, 60.0),
    );
    let x_star = 0.1 * 0.9;
    let slow = -2.0 + 3.0_f64.sqrt();
    let s = 3.0_f64.sqrt();
    let (r1, r2) = (slow, -2.0 - s);
    for k in (0..traj.len()).step_by(1000) {
        let t = traj.t[k];
        let exact =
            x_star + (2.0 - x_star) * (r2 * (r1 * t).exp() - r1 * (r2 * t).exp()) / (r2 - r1);
        assert!((traj.x_at(k)[1] - exact).abs() < 1e-3, "t={t}");
    }
    assert_eq!(result.movements(), 1);
    assert!(result.rest_time.is_none());
    assert!(result.state.v[1] < 0.0);
}
