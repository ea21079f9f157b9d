//! `larvamech sweep`: rows in order, resume, thread-count independence, bad sweep files.

mod common;

use common::larvamech;
use predicates::prelude::*;
use std::fs;
use std::path::{Path, PathBuf};

const BASE: &str = r#"
[friction]
gamma = 0.9
gamma_fb = 0.4
gamma_ks = 0.1
[initial]
x = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]
[run]
dt = 1e-3
t_end = 5.0
"#;

fn write(dir: &Path, sweep: &str) -> PathBuf {
    common::write(dir, "sweep.toml", &format!("{BASE}\n[sweep]\n{sweep}"))
}

fn sweep(file: &Path, out: &Path, extra: &[&str], threads: &str) -> assert_cmd::assert::Assert {
    larvamech()
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(extra)
        .env("RAYON_NUM_THREADS", threads)
        .assert()
}

fn table(out: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(out.join("runs.csv")).unwrap();
    let mut rows = vec![
        r.headers()
            .unwrap()
            .iter()
            .map(String::from)
            .collect::<Vec<_>>(),
    ];
    rows.extend(
        r.records()
            .map(|rec| rec.unwrap().iter().map(String::from).collect()),
    );
    rows
}

#[test]
fn grid_rows_come_in_order_with_their_parameters_and_summaries() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(
        tmp.path(),
        "\"damping.zeta\" = { start = 0.0, stop = 1.0, num = 3 }\n\"friction.gamma_fb\" = [0.4, 1.0]\n",
    );
    let out = tmp.path().join("out");
    sweep(&file, &out, &["-q"], "2").success();
    let rows = table(&out);
    assert_eq!(
        &rows[0][..4],
        ["run", "damping.zeta", "friction.gamma_fb", "status"]
    );
    for column in [
        "movements",
        "rest_time",
        "centre_of_mass_displacement",
        "balance_error",
        "diverged",
        "kinetic",
        "friction",
    ] {
        assert!(rows[0].iter().any(|c| c == column), "no column {column}");
    }
    let params: Vec<(String, String, String)> = rows[1..]
        .iter()
        .map(|r| (r[0].clone(), r[1].clone(), r[2].clone()))
        .collect();
    let expected: Vec<(String, String, String)> = [
        ("0", "0", "0.4"),
        ("1", "0", "1"),
        ("2", "0.5", "0.4"),
        ("3", "0.5", "1"),
        ("4", "1", "0.4"),
        ("5", "1", "1"),
    ]
    .iter()
    .map(|(a, b, c)| (a.to_string(), b.to_string(), c.to_string()))
    .collect();
    assert_eq!(params, expected);
    // Each row is the same run `larvamech run` would do.
    let single = tmp.path().join("single.toml");
    fs::write(
        &single,
        format!("{BASE}\n[damping]\nzeta = 0.5\n").replace("gamma_fb = 0.4", "gamma_fb = 1.0"),
    )
    .unwrap();
    let run_out = tmp.path().join("single");
    larvamech()
        .arg("run")
        .arg(&single)
        .arg("--out")
        .arg(&run_out)
        .arg("-q")
        .assert()
        .success();
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(run_out.join("summary.json")).unwrap()).unwrap();
    let col = |name: &str| rows[0].iter().position(|c| c == name).unwrap();
    assert_eq!(rows[4][col("movements")], summary["movements"].to_string());
    assert_eq!(
        rows[4][col("balance_error")].parse::<f64>().unwrap(),
        summary["energy"]["balance_error"].as_f64().unwrap()
    );
    assert!(out.join("runs.parquet").metadata().unwrap().len() > 0);
}

#[test]
fn zip_pairs_lists_and_refuses_unequal_lengths() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(
        tmp.path(),
        "\"damping.zeta\" = [0.0, 0.5]\n\"friction.gamma_fb\" = [0.4, 1.0]\nmode = \"zip\"\n",
    );
    let out = tmp.path().join("out");
    sweep(&file, &out, &["-q"], "2").success();
    let rows = table(&out);
    assert_eq!(rows.len(), 3);
    assert_eq!((&rows[1][1][..], &rows[1][2][..]), ("0", "0.4"));
    assert_eq!((&rows[2][1][..], &rows[2][2][..]), ("0.5", "1"));
    let file = write(
        tmp.path(),
        "\"damping.zeta\" = [0.0, 0.5, 1.0]\n\"friction.gamma_fb\" = [0.4, 1.0]\nmode = \"zip\"\n",
    );
    sweep(&file, &tmp.path().join("o2"), &[], "2")
        .failure()
        .code(2)
        .stderr(predicate::str::contains("needs lists of one length"));
}

#[test]
fn resumed_sweep_equals_an_uninterrupted_one_whatever_the_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(
        tmp.path(),
        "\"damping.zeta\" = { start = 0.0, stop = 1.0, num = 7 }\n\"control.d\" = [0.1, inf]\n",
    );
    let whole = tmp.path().join("whole");
    sweep(&file, &whole, &["-q"], "1").success();
    let parts = tmp.path().join("parts");
    sweep(&file, &parts, &["-q", "--limit", "5"], "2")
        .success()
        .stderr(predicate::str::contains(
            "stopped at --limit after 5 of 14 runs",
        ));
    assert_eq!(table(&parts).len(), 6, "a valid partial table");
    sweep(&file, &parts, &["-q", "--resume", "--limit", "4"], "2").success();
    sweep(&file, &parts, &["-q", "--resume"], "1").success();
    assert_eq!(
        fs::read(whole.join("runs.csv")).unwrap(),
        fs::read(parts.join("runs.csv")).unwrap()
    );
    assert_eq!(
        fs::read(whole.join("runs.parquet")).unwrap(),
        fs::read(parts.join("runs.parquet")).unwrap()
    );
    let two = tmp.path().join("two");
    sweep(&file, &two, &["-q"], "2").success();
    assert_eq!(
        fs::read(whole.join("runs.csv")).unwrap(),
        fs::read(two.join("runs.csv")).unwrap()
    );
    // Resuming with a different sweep is refused.
    let other = write(
        tmp.path(),
        "\"damping.zeta\" = { start = 0.0, stop = 2.0, num = 7 }\n\"control.d\" = [0.1, inf]\n",
    );
    sweep(&other, &parts, &["--resume"], "2")
        .failure()
        .code(2)
        .stderr(predicate::str::contains("the [sweep] table differs"));
}

#[test]
fn log_ranges_trajectories_and_bad_sweeps() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(
        tmp.path(),
        "\"damping.zeta\" = { start = 0.01, stop = 1.0, num = 3, scale = \"log\" }\n",
    );
    let out = tmp.path().join("out");
    sweep(&file, &out, &["-q", "--keep-trajectories"], "2").success();
    let rows = table(&out);
    let zetas: Vec<f64> = rows[1..].iter().map(|r| r[1].parse().unwrap()).collect();
    assert_eq!(zetas[0], 0.01);
    assert!((zetas[1] - 0.1).abs() < 1e-12);
    assert_eq!(zetas[2], 1.0);
    for k in 0..3 {
        assert!(out.join(format!("trajectories/run_{k:06}.npz")).exists());
    }
    for (sweep_text, message) in [
        (
            "\"damping.zeta\" = [-1.0, 0.5]\n",
            "damping.zeta = -1 is not allowed",
        ),
        (
            "\"damping.zeta\" = { start = 0.0, stop = 1.0 }\n",
            "needs `num`",
        ),
        (
            "\"damping.zeta\" = { start = 0.0, stop = 1.0, num = 3, scale = \"log\" }\n",
            "a log range needs start > 0",
        ),
        ("\"damping.zeta\" = []\n", "give at least one value"),
        ("mode = \"grid\"\n", "names no parameter"),
        ("\"damping.zetta\" = [0.1]\n", "unknown field `zetta`"),
        (
            "\"initial.x[20]\" = [0.1]\n",
            "has 11 entries, so [20] does not exist",
        ),
    ] {
        let file = write(tmp.path(), sweep_text);
        let o = tmp.path().join("bad");
        sweep(&file, &o, &[], "2")
            .failure()
            .code(2)
            .stderr(predicate::str::contains(message));
        assert!(
            !o.join("runs.csv").exists(),
            "a refused sweep wrote a table"
        );
    }
}

#[test]
fn a_swept_list_entry_changes_only_that_entry() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "\"initial.x[10]\" = [-1.0, -2.0]\n");
    let out = tmp.path().join("out");
    sweep(&file, &out, &["-q"], "2").success();
    let rows = table(&out);
    let initial = rows[0].iter().position(|c| c == "initial_energy").unwrap();
    // The head (node 10) displaced by c in the default rigid body strains only the head segment
    // (the rigid link carries no spring energy, docs/model.md §1): U0 = c²/2.
    assert_eq!(rows[1][initial].parse::<f64>().unwrap(), 0.5);
    assert_eq!(rows[2][initial].parse::<f64>().unwrap(), 2.0);
}

#[test]
fn oversized_sweeps_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(
        tmp.path(),
        "\"damping.zeta\" = { start = 0.0, stop = 1.0, num = 100000000000 }\n",
    );
    sweep(&file, &tmp.path().join("o"), &[], "2")
        .failure()
        .code(2)
        .stderr(predicate::str::contains(
            "must be an integer from 1 to 10000000",
        ));
    let file = write(
        tmp.path(),
        "\"damping.zeta\" = { start = 0.0, stop = 1.0, num = 10000 }\n\"friction.gamma\" = { start = 0.0, stop = 1.0, num = 10000 }\n",
    );
    sweep(&file, &tmp.path().join("o"), &[], "2")
        .failure()
        .code(2)
        .stderr(predicate::str::contains(
            "the sweep has 100000000 runs; at most 10000000",
        ));
}

#[test]
fn scheme_can_be_swept_and_exact_rows_count_events() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(
        tmp.path(),
        "\"run.scheme\" = [\"symplectic\", \"exact\"]\n\"friction.gamma_fb\" = [0.4, 1.0]\n",
    );
    let out = tmp.path().join("out");
    sweep(&file, &out, &["--quiet"], "2").success();
    let rows = table(&out);
    let col = |name: &str| rows[0].iter().position(|c| c == name).unwrap();
    let (scheme, events, movements) = (col("run.scheme"), col("events"), col("movements"));
    assert_eq!(rows.len(), 5);
    // The first key varies slowest: rows 1–2 symplectic (no events), 3–4 exact.
    for r in &rows[1..3] {
        assert_eq!(r[scheme], "symplectic");
        assert_eq!(r[events], "0");
    }
    for r in &rows[3..5] {
        assert_eq!(r[scheme], "exact");
        assert!(r[events].parse::<u64>().unwrap() > 0);
    }
    // An exact row is the run of its config: compare with `larvamech run`.
    let config = tmp.path().join("one.toml");
    fs::write(
        &config,
        BASE.replace("[run]", "[run]\nscheme = \"exact\"")
            .replace("gamma_fb = 0.4", "gamma_fb = 1.0"),
    )
    .unwrap();
    let one = tmp.path().join("one");
    larvamech()
        .args(["run", "--quiet", "--out"])
        .arg(&one)
        .arg(&config)
        .assert()
        .success();
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(one.join("summary.json")).unwrap()).unwrap();
    assert_eq!(rows[4][movements], summary["movements"].to_string());
    assert_eq!(rows[4][events], summary["events"].to_string());
}
