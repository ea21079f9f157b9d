//! The real `larvamech` binary, run in temporary directories as a user would run it.

mod common;

use common::{examples, larvamech, stderr_of};
use predicates::prelude::*;
use std::fs;
use std::path::{Path, PathBuf};

/// A short version of the Fig. 4A example, so the tests stay quick.
const SHORT_WAVE: &str = r#"
[body]
nodes = 11
topology = "ring"
[friction]
gamma = 0.9
gamma_fb = 0.4
gamma_ks = 0.1
[initial]
x = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]
[run]
dt = 1e-3
t_end = 2.0
record_every = 10
"#;

fn write_config(dir: &Path, text: &str) -> PathBuf {
    common::write(dir, "config.toml", text)
}

/// Runs a config that must be refused and returns its stderr.
fn refused(text: &str) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let config = write_config(tmp.path(), text);
    let out = tmp.path().join("out");
    let assert = larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .code(2);
    let stderr = stderr_of(&assert);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !out.exists() || fs::read_dir(&out).unwrap().next().is_none(),
        "a refused run left files behind"
    );
    stderr
}

#[test]
fn run_writes_summary_trajectory_and_npz() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write_config(tmp.path(), SHORT_WAVE);
    let out = tmp.path().join("out");
    larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("ledger balance error"));

    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "t_end",
        "steps",
        "x_final",
        "v_final",
        "movements",
        "movements_per_node",
        "rest_time",
        "centre_of_mass_displacement",
        "energy",
        "config",
        "version",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    for key in [
        "kinetic",
        "elastic",
        "viscous",
        "friction",
        "muscle_work",
        "drive_work",
        "initial",
        "balance_error",
    ] {
        assert!(summary["energy"][key].is_number(), "energy.{key}");
    }
    assert_eq!(summary["steps"], 2000);
    assert_eq!(summary["t_end"], 2.0);
    assert_eq!(summary["x_final"].as_array().unwrap().len(), 11);
    let per_node: u64 = summary["movements_per_node"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(summary["movements"].as_u64().unwrap(), per_node);
    // The resolved config spells out the defaults that were not in the file.
    assert_eq!(summary["config"]["run"]["scheme"], "symplectic");
    assert_eq!(summary["config"]["damping"]["zeta"], 0.0);
    assert_eq!(
        summary["config"]["initial"]["v"].as_array().unwrap().len(),
        11
    );

    let csv = fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut expected = vec!["t".to_string()];
    expected.extend((0..11).map(|i| format!("x{i}")));
    expected.extend((0..11).map(|i| format!("v{i}")));
    assert_eq!(header, expected);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 201, "t = 0, 0.01, ..., 2");
    assert_eq!(rows[0][11], -2.0);
    assert_eq!(rows.last().unwrap()[0], 2.0);
    let x_final: Vec<f64> = summary["x_final"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(&rows.last().unwrap()[1..12], &x_final[..]);

    let mut npz =
        ndarray_npy::NpzReader::new(fs::File::open(out.join("trajectory.npz")).unwrap()).unwrap();
    let t: ndarray::Array1<f64> = npz.by_name("t").unwrap();
    let x: ndarray::Array2<f64> = npz.by_name("x").unwrap();
    let v: ndarray::Array2<f64> = npz.by_name("v").unwrap();
    let u: ndarray::Array2<f64> = npz.by_name("u").unwrap();
    assert_eq!(t.len(), 201);
    assert_eq!(x.dim(), (201, 11));
    assert_eq!(v.dim(), (201, 11));
    assert_eq!(u.dim(), (201, 11), "the ring has 11 segments");
    assert_eq!(x[[200, 3]], rows[200][4]);

    let tensions = fs::read_to_string(out.join("tensions.csv")).unwrap();
    assert!(tensions.starts_with("t,u0,u1,"));
    // No temporary files are left behind.
    let names: Vec<String> = fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}

#[test]
fn same_config_gives_byte_identical_files() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write_config(tmp.path(), SHORT_WAVE);
    for out in ["a", "b"] {
        larvamech()
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(tmp.path().join(out))
            .arg("--quiet")
            .assert()
            .success()
            .stdout("");
    }
    for file in [
        "summary.json",
        "trajectory.csv",
        "tensions.csv",
        "trajectory.npz",
    ] {
        assert_eq!(
            fs::read(tmp.path().join("a").join(file)).unwrap(),
            fs::read(tmp.path().join("b").join(file)).unwrap(),
            "{file} differs"
        );
    }
}

#[test]
fn non_empty_output_directory_is_refused_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write_config(tmp.path(), SHORT_WAVE);
    let out = tmp.path().join("out");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("precious.txt"), "keep me").unwrap();
    larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .code(2)
        .stderr(predicate::str::contains(
            "exists and is not empty; refusing to overwrite results",
        ))
        .stderr(predicate::str::contains("--force"));
    assert!(!out.join("summary.json").exists());
    larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .arg("--force")
        .assert()
        .success();
    assert!(out.join("summary.json").exists());
    assert_eq!(
        fs::read_to_string(out.join("precious.txt")).unwrap(),
        "keep me"
    );
}

#[test]
fn examples_run() {
    for example in ["fig4a_passive_wave.toml", "fig6_positive_feedback.toml"] {
        let tmp = tempfile::tempdir().unwrap();
        let text = fs::read_to_string(examples().join(example)).unwrap();
        // Shortened, so the test is quick; everything else as shipped.
        let text = text.replace("t_end = 60.0", "t_end = 3.0");
        let config = write_config(tmp.path(), &text);
        larvamech()
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(tmp.path().join("out"))
            .assert()
            .success();
    }
}

#[test]
fn missing_config_file_is_reported() {
    let tmp = tempfile::tempdir().unwrap();
    larvamech()
        .args(["run", "no/such/config.toml", "--out"])
        .arg(tmp.path().join("out"))
        .assert()
        .failure()
        .code(2)
        .stderr(predicate::str::contains(
            "cannot read the config file no/such/config.toml",
        ));
}

#[test]
fn toml_syntax_error_gives_line_and_column() {
    let err = refused("[body]\nnodes = 11\n[friction\ngamma = 0.9\n");
    assert!(err.contains("config.toml:3:10"), "{err}");
}

#[test]
fn unknown_key_is_an_error_that_lists_the_known_ones() {
    let err = refused("[friction]\ngamma = 0.9\ngama_fb = 0.4\n");
    assert!(err.contains("config.toml:3:1: unknown field `gama_fb`, expected one of `gamma`, `gamma_fb`, `gamma_ks`"), "{err}");
    let err = refused("[bdy]\nnodes = 11\n");
    assert!(err.contains("unknown field `bdy`"), "{err}");
}

#[test]
fn unknown_topology_and_scheme_are_named() {
    let err = refused("[body]\ntopology = \"donut\"\n");
    assert!(
        err.contains("unknown variant `donut`, expected one of `ring`, `rigid`, `open`"),
        "{err}"
    );
    let err = refused("[run]\nscheme = \"rk4\"\n");
    assert!(
        err.contains("unknown variant `rk4`, expected one of `euler`, `symplectic`, `exact`"),
        "{err}"
    );
}

#[test]
fn out_of_range_values_name_field_value_and_allowed_range() {
    for (config, expected) in [
        (
            "[damping]\nzeta = -0.5\n",
            "config.toml:2:8: damping.zeta = -0.5 is not allowed: must be finite and >= 0",
        ),
        (
            "[friction]\ngamma = -1.0\n",
            "friction.gamma = -1 is not allowed: must be finite and >= 0",
        ),
        (
            "[friction]\ngamma = nan\n",
            "friction.gamma = NaN is not allowed",
        ),
        (
            "[friction]\ngamma_fb = 0.0\n",
            "config.toml:2:12: friction.gamma_fb = 0 is not allowed: must be finite and > 0",
        ),
        (
            "[friction]\ngamma_ks = 1.2\n",
            "friction.gamma_ks = 1.2 is not allowed: must lie in [0, 1]",
        ),
        (
            "[control]\nd = -0.1\n",
            "control.d = -0.1 is not allowed: must be >= 0",
        ),
        (
            "[body]\nnodes = 2\n",
            "body.nodes = 2 is not allowed: the rigid topology needs at least 3 nodes",
        ),
        (
            "[body]\nnodes = 1\ntopology = \"open\"\n",
            "body.nodes = 1 is not allowed: the open topology needs at least 2 nodes",
        ),
        (
            "[body]\npinned = [0, 11]\n",
            "config.toml:2:14: body.pinned[1] = 11 is not allowed: node indices run from 0 to 10",
        ),
        (
            "[initial]\nx = [0.0, 1.0]\n",
            "initial.x = a list of 2 is not allowed: must list 11 values, one per node",
        ),
        (
            "[body]\nnodes = 3\ntopology = \"rigid\"\n[initial]\nv = [1.0, 0.0, 0.5]\n",
            "initial.v[2] = 0.5 is not allowed: must equal initial.v[0] = 1: the rigid topology moves head and tail as one body",
        ),
        (
            "[body]\npinned = [1]\n[initial]\nv = [0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
            "initial.v[1] = 0.3 is not allowed: must be 0: node 1 is pinned",
        ),
        (
            "[run]\ndt = 0.0\n",
            "config.toml:2:6: run.dt = 0 is not allowed: must be finite and > 0",
        ),
        ("[run]\ndt = -1e-3\n", "run.dt = -0.001 is not allowed"),
        (
            "[run]\nt_end = 0.0\n",
            "run.t_end = 0 is not allowed: must be finite and > 0",
        ),
        ("[run]\nt_end = -5.0\n", "run.t_end = -5 is not allowed"),
        (
            "[run]\nrecord_every = 0\n",
            "run.record_every = 0 is not allowed: must be >= 1",
        ),
        (
            "[control]\nkind = \"feedback\"\nbeta = -1.0\n",
            "control.beta = -1 is not allowed: must be finite and >= 0",
        ),
        (
            "[control]\nkind = \"feedback\"\n",
            "control.kind = \"feedback\" needs a gain: control.beta is missing",
        ),
        (
            "[[drive]]\nnodes = [0]\namplitude = 1.0\nomega = inf\n",
            "config.toml:4:9: drive[0].omega = inf is not allowed: must be finite and >= 0",
        ),
        (
            "[[drive]]\nnodes = [20]\namplitude = 1.0\nomega = 1.0\n",
            "drive[0].nodes = 20 is not allowed",
        ),
        (
            "[[drive]]\nnodes = [0]\namplitude = 1.0\nomega = 1.0\n[run]\nstop_at_rest = true\n",
            "run.stop_at_rest = true cannot be used with [[drive]]",
        ),
        (
            "[run]\ndt = \"fast\"\n",
            "invalid type: string \"fast\", expected f64",
        ),
        (
            "[body]\nnodes = -3\n",
            "invalid value: integer `-3`, expected usize",
        ),
    ] {
        let err = refused(config);
        assert!(
            err.contains(expected),
            "for\n{config}\nexpected `{expected}` in\n{err}"
        );
    }
}

#[test]
fn dimensional_parameters_are_accepted_and_reduced() {
    let tmp = tempfile::tempdir().unwrap();
    // m = k = b = 1 and g = 1: the dimensional numbers equal the nondimensional ones, except
    // eta = 2 zeta.
    let config = write_config(
        tmp.path(),
        "[dimensional]\nm = 1.0\nk = 1.0\neta = 0.5\nmu = 0.9\ng = 1.0\nb = 1.0\nmu_fb = 0.4\nmu_ks = 0.1\n[run]\nt_end = 0.5\n",
    );
    larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(tmp.path().join("out"))
        .arg("-q")
        .assert()
        .success();
    let err = refused(
        "[dimensional]\nm = 1.0\nk = 0.0\neta = 0.5\nmu = 0.9\ng = 1.0\nb = 1.0\nmu_fb = 0.4\nmu_ks = 0.1\n",
    );
    assert!(
        err.contains("config.toml:3:5: dimensional.k = 0 is not allowed: must be finite and > 0"),
        "{err}"
    );
    let err = refused(
        "[dimensional]\nm = 1.0\nk = 1.0\neta = 0.5\nmu = 0.9\ng = 1.0\nb = 1.0\nmu_fb = 0.4\nmu_ks = 0.1\n[friction]\ngamma = 1.0\n",
    );
    assert!(
        err.contains("[friction] and [dimensional] are both given"),
        "{err}"
    );
}

#[test]
fn divergence_is_reported_with_time_and_exit_code_3() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write_config(
        tmp.path(),
        "[initial]\nx = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]\n[control]\nkind = \"feedback\"\nbeta = 3.0\n[run]\nt_end = 1000.0\nrecord_every = 1000\n",
    );
    let out = tmp.path().join("out");
    larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .code(3)
        .stderr(
            predicate::str::is_match(
                "the run diverged at t = [0-9.]+: the (position|velocity) of node [0-9]+ became",
            )
            .unwrap(),
        );
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "diverged");
    assert!(summary["divergence"]["t"].as_f64().unwrap() > 0.0);
    assert!(
        summary["x_final"]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v.is_number()),
        "the kept state is finite"
    );
}

#[test]
fn modes_json_lists_ring_frequencies_ascending() {
    let assert = larvamech()
        .args(["modes", "--nodes", "11", "--topology", "ring", "--json"])
        .assert()
        .success();
    let doc: serde_json::Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    let omega: Vec<f64> = doc["omega"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let mut expected: Vec<f64> = (0..11)
        .map(|k| 2.0 * (std::f64::consts::PI * k as f64 / 11.0).sin())
        .collect();
    expected.sort_by(f64::total_cmp);
    assert_eq!(omega.len(), 11);
    for (w, e) in omega.iter().zip(&expected) {
        assert!((w - e).abs() < 1e-12, "{w} vs {e}");
    }
    assert_eq!(omega[0], 0.0);
    let shapes = doc["shapes"].as_array().unwrap();
    assert_eq!(shapes.len(), 11);
    assert!(shapes.iter().all(|s| s.as_array().unwrap().len() == 11));
}

#[test]
fn modes_table_and_bad_arguments() {
    larvamech()
        .args(["modes", "--nodes", "5", "--topology", "open"])
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "normal modes of a 5-node open body",
        ))
        .stdout(predicate::str::contains("0.618034"));
    larvamech()
        .args(["modes", "--nodes", "2"])
        .assert()
        .failure()
        .code(2)
        .stderr(predicate::str::contains(
            "--nodes = 2 is not allowed: the ring topology needs at least 3 nodes",
        ));
    larvamech()
        .args(["modes", "--topology", "donut"])
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "unknown topology `donut`: expected one of ring, rigid, open",
        ));
}

#[test]
fn runaway_sizes_are_refused_before_running() {
    let err = refused("[run]\ndt = 1e-320\n");
    assert!(
        err.contains("run.dt = 1e-320 is not allowed: t_end / dt = inf steps is more than 1e12"),
        "{err}"
    );
    let err = refused("[run]\nt_end = 1e6\nrecord_every = 1\n");
    assert!(
        err.contains("run.record_every = 1 is not allowed here: it would record"),
        "{err}"
    );
    let err = refused("[body]\nnodes = 2000000\n");
    assert!(
        err.contains("body.nodes = 2000000 is not allowed: at most 1000000 nodes"),
        "{err}"
    );
    larvamech()
        .args(["modes", "--nodes", "100000", "--json"])
        .assert()
        .failure()
        .code(2)
        .stderr(predicate::str::contains(
            "--nodes = 100000 is not allowed: normal modes are computed from the dense",
        ));
}

#[test]
fn exact_scheme_runs_from_a_config_and_reports_its_events() {
    let tmp = tempfile::tempdir().unwrap();
    let text = SHORT_WAVE
        .replace(
            "dt = 1e-3",
            "scheme = \"exact\"\ndt = 1e-2\nstop_at_rest = true",
        )
        .replace("t_end = 2.0", "t_end = 40.0");
    let config = write_config(tmp.path(), &text);
    let out = tmp.path().join("out");
    larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("closed-form spans and"));
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scheme"], "exact");
    assert_eq!(summary["status"], "at_rest");
    assert!(summary["events"].as_u64().unwrap() > 0);
    assert!(summary["energy"]["balance_error"].as_f64().unwrap() < 1e-10);
    // The samples sit on the dt × record_every grid of the config, then the rest time.
    let csv = fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let times: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times[1], 0.1);
    assert_eq!(
        *times.last().unwrap(),
        summary["rest_time"].as_f64().unwrap()
    );
}

#[test]
fn event_limit_is_reported_with_exit_code_3_and_the_results_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let text = SHORT_WAVE.replace("dt = 1e-3", "scheme = \"exact\"\nmax_events = 2");
    let config = write_config(tmp.path(), &text);
    let out = tmp.path().join("out");
    larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .code(3)
        .stderr(
            predicate::str::contains("after").and(predicate::str::contains("run.max_events = 2")),
        );
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "too_many_events");
    assert!(summary["event_limit"]["events"].as_u64().unwrap() > 2);
    let err = refused(&SHORT_WAVE.replace("dt = 1e-3", "scheme = \"exact\"\nmax_events = 0"));
    assert!(
        err.contains("run.max_events = 0 is not allowed: must be >= 1"),
        "{err}"
    );
}

#[test]
fn convergence_command_writes_the_study_and_states_the_papers_test() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("conv");
    larvamech()
        .args([
            "convergence",
            "--quiet",
            "--dt-max",
            "1e-2",
            "--dt-min",
            "1e-3",
            "--t-end",
            "5",
            "--out",
        ])
        .arg(&out)
        .assert()
        .success();
    for f in [
        "report.html",
        "claims.json",
        "convergence/convergence.png",
        "convergence/convergence.svg",
        "convergence/convergence_errors.csv",
        "convergence/convergence_orders.csv",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let claims = fs::read_to_string(out.join("claims.json")).unwrap();
    assert!(claims.contains("euler_ledger_criterion"));
    larvamech()
        .args([
            "convergence",
            "--dt-max",
            "1e-3",
            "--dt-min",
            "1e-2",
            "--out",
        ])
        .arg(tmp.path().join("bad"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "--dt-min = 0.01 is not allowed: must not exceed --dt-max = 0.001",
        ));
}
