//! The `serde` feature: parameters, settings and results read and written as JSON.
#![cfg(feature = "serde")]

use larvamech::*;

#[test]
fn model_params_read_from_json_with_defaults_and_infinite_limit() {
    let p: ModelParams = serde_json::from_str(
        r#"{ "body": { "nodes": 7, "topology": "ring-passive-link" },
             "friction": { "gamma_fb": 0.4 },
             "drives": [ { "nodes": [0], "amplitude": 1.0, "omega": 0.5 } ] }"#,
    )
    .unwrap();
    assert_eq!(p.body.nodes, 7);
    assert_eq!(p.body.topology, Topology::RingPassiveLink);
    assert_eq!(p.friction.gamma, FrictionParams::default().gamma);
    assert_eq!(p.friction.gamma_fb, 0.4);
    assert_eq!(p.muscle_limit, f64::INFINITY);
    assert_eq!(p.drives[0].phase, 0.0);
    // ∞ is written as a string JSON can hold, and read back.
    let text = serde_json::to_string(&p).unwrap();
    assert!(text.contains(r#""muscle_limit":"inf""#), "{text}");
    assert_eq!(serde_json::from_str::<ModelParams>(&text).unwrap(), p);
    let finite: ModelParams = serde_json::from_str(r#"{ "muscle_limit": 0.1 }"#).unwrap();
    assert_eq!(finite.muscle_limit, 0.1);
}

#[test]
fn unknown_fields_are_refused_by_name() {
    for (json, field) in [
        (r#"{ "zeta": 0.1, "zetta": 2 }"#, "zetta"),
        (r#"{ "body": { "node": 3 } }"#, "node"),
        (r#"{ "friction": { "gama": 3 } }"#, "gama"),
    ] {
        let err = serde_json::from_str::<ModelParams>(json)
            .unwrap_err()
            .to_string();
        assert!(err.contains(field), "{err}");
    }
    let err = serde_json::from_str::<RunSettings>(r#"{ "dt": 0.01, "tend": 3 }"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("tend"), "{err}");
    let err = serde_json::from_str::<RunSettings>(r#"{ "scheme": "rk4" }"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("rk4"), "{err}");
}

#[test]
fn settings_dimensional_and_results_round_trip() {
    let s: RunSettings =
        serde_json::from_str(r#"{ "scheme": "exact", "t_end": 5, "stop_at_rest": true }"#).unwrap();
    assert_eq!(s.scheme, Scheme::Exact);
    assert_eq!(s.t_end, 5.0);
    assert_eq!(s.dt, RunSettings::default().dt);
    assert_eq!(
        serde_json::from_str::<RunSettings>(&serde_json::to_string(&s).unwrap()).unwrap(),
        s
    );

    let d = DimensionalParams {
        m: 1.0,
        k: 2.0,
        eta: 0.1,
        mu: 0.3,
        g: 9.81,
        b: 0.5,
        mu_fb: 0.4,
        mu_ks: 0.1,
        d: f64::INFINITY,
    };
    let back: DimensionalParams =
        serde_json::from_str(&serde_json::to_string(&d).unwrap()).unwrap();
    assert_eq!(back, d);

    let model = Model::new(ModelParams::default()).unwrap();
    let mut x = vec![0.0; 11];
    x[10] = -2.0;
    let initial = State::new(&model, x, vec![0.0; 11]).unwrap();
    let settings = RunSettings {
        t_end: 5.0,
        ..RunSettings::default()
    };
    let result = run(&model, &Passive, initial, settings, &mut NoRecord).unwrap();
    let text = serde_json::to_string(&result).unwrap();
    assert!(text.contains(r#""termination":"completed""#), "{text}");
    let back: RunResult = serde_json::from_str(&text).unwrap();
    assert_eq!(back, result);
    let report: EnergyReport =
        serde_json::from_str(&serde_json::to_string(&result.energy).unwrap()).unwrap();
    assert_eq!(report, result.energy);
}

#[test]
fn a_divergence_with_a_nan_value_round_trips() {
    let t = Termination::Diverged(Divergence {
        t: 1.5,
        node: 3,
        quantity: Quantity::Velocity,
        value: f64::NAN,
    });
    let text = serde_json::to_string(&t).unwrap();
    assert!(
        text.contains(r#""value":"nan""#) && text.contains("diverged"),
        "{text}"
    );
    let Termination::Diverged(d) = serde_json::from_str::<Termination>(&text).unwrap() else {
        panic!("{text}");
    };
    assert!(d.value.is_nan() && d.t == 1.5 && d.node == 3 && d.quantity == Quantity::Velocity);
    let cancelled = serde_json::to_string(&Termination::Cancelled).unwrap();
    assert_eq!(cancelled, r#""cancelled""#);
}
