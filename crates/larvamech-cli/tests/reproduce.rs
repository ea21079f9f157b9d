//! `larvamech reproduce` on reduced grids: files, report, claims, determinism.

mod common;

use common::larvamech;
use predicates::prelude::*;
use std::fs;
use std::path::Path;

const REDUCED: &[&str] = &[
    "--set",
    "fig3_t_end=10",
    "--set",
    "fig4_t_end=20",
    "--set",
    "fig4c_zeta_step=0.5",
    "--set",
    "fig4c_t_max=30",
    "--set",
    "fig5_points=16",
    "--set",
    "fig5_cycles=8",
    "--set",
    "fig5_dt=0.02",
    "--set",
    "fig7_points=5",
    "--set",
    "fig7_window=20",
    "--set",
    "convergence_dt_min=1e-3",
    "--set",
    "convergence_fit_dt_max=1e-2",
    "--set",
    "convergence_t_end=5",
    "--set",
    "fig7_root_step=0.05",
    "--set",
    "fig7c_d=0.1",
    "--set",
    "fig7c_gamma_fb=0.4",
    "--set",
    "fig7c_compressions=2",
    "--set",
    "fig7c_windows=20",
    "--set",
    "fig6b_compressions=2",
    "--set",
    "fig6b_t_end=20",
    "--set",
    "fig6b_beta_step=0.05",
    "--set",
    "fig5c_amplitudes=5",
    "--set",
    "fig5c_points=11",
];

fn reproduce(out: &Path, extra: &[&str], threads: &str) -> assert_cmd::assert::Assert {
    larvamech()
        .arg("reproduce")
        .arg("--out")
        .arg(out)
        .args(REDUCED)
        .args(extra)
        .env("RAYON_NUM_THREADS", threads)
        .assert()
}

#[test]
fn reproduce_writes_every_figure_claims_and_a_self_contained_report() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    reproduce(&out, &[], "2")
        .success()
        .stdout(predicate::str::contains("claims confirmed"));

    let ids = [
        "fig3a",
        "fig3b",
        "fig3c",
        "fig4a",
        "fig4b",
        "fig4c",
        "fig5a",
        "fig5b",
        "fig5c",
        "fig6",
        "fig6b",
        "fig7a",
        "fig7b",
        "fig7c",
        "convergence",
    ];
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    let md = fs::read_to_string(out.join("report.md")).unwrap();
    for id in ids {
        let dir = out.join(id);
        assert!(
            dir.join(format!("{id}.png")).metadata().unwrap().len() > 1000,
            "{id}.png"
        );
        let svg = fs::read_to_string(dir.join(format!("{id}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("</svg>"),
            "{id}.svg"
        );
        let csvs: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "csv"))
            .collect();
        assert!(!csvs.is_empty(), "{id} has no data");
        for csv in csvs {
            let mut reader = csv::Reader::from_path(&csv).unwrap();
            let headers = reader.headers().unwrap().clone();
            let width = headers.len();
            let mut rows = 0;
            for record in reader.records() {
                let record = record.unwrap();
                assert_eq!(record.len(), width);
                for (name, field) in headers.iter().zip(record.iter()) {
                    // Text: a topology's name; empty: a threshold or root that does not exist.
                    if name == "topology" {
                        assert!(
                            ["rigid", "ring", "ring-passive-link", "open"].contains(&field),
                            "{}: `{field}` is not a topology",
                            csv.display()
                        );
                        continue;
                    }
                    if field.is_empty() && (name == "beta_min" || name == "beta_zero") {
                        continue;
                    }
                    field
                        .parse::<f64>()
                        .unwrap_or_else(|_| panic!("{}: `{field}` is not a number", csv.display()));
                }
                rows += 1;
            }
            assert!(rows > 0, "{} is empty", csv.display());
        }
        assert!(
            html.contains(&format!("id=\"{id}\"")),
            "report.html lacks {id}"
        );
        assert!(
            md.contains(&format!("![{id}]({id}/{id}.png)")),
            "report.md lacks {id}"
        );
    }
    // Self-contained: images embedded, nothing fetched.
    assert_eq!(html.matches("data:image/png;base64,").count(), ids.len());
    assert!(!html.contains("http://") && !html.contains("https://") && !html.contains("<script"));
    for heading in ["Claims", "Provenance", "Parameters", "under every reading"] {
        assert!(html.contains(heading), "report.html lacks {heading}");
    }
    let columns = fs::read_to_string(out.join("fig4c").join("fig4c_movements.csv")).unwrap();
    assert!(columns.starts_with("series,zeta,movements\n"));

    let claims: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("claims.json")).unwrap()).unwrap();
    let claims = claims["claims"].as_array().unwrap();
    assert!(claims.len() >= 10);
    for c in claims {
        for key in ["id", "figure", "statement", "measured"] {
            assert!(
                c[key].as_str().is_some_and(|s| !s.is_empty()),
                "{key} in {c}"
            );
        }
        assert!(c["holds"].is_boolean());
        let readings = c["readings"].as_array().unwrap();
        assert!(!readings.is_empty(), "{} has no readings", c["id"]);
        for r in readings {
            assert!(
                r["reading"].is_object() && r["holds"].is_boolean() && r["measured"].is_string()
            );
        }
        assert!(
            html.contains(c["id"].as_str().unwrap())
                || html.contains(&html_escape(c["statement"].as_str().unwrap()))
        );
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[test]
fn data_files_are_identical_whatever_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let (one, two) = (tmp.path().join("one"), tmp.path().join("two"));
    for (dir, threads) in [(&one, "1"), (&two, "2")] {
        reproduce(dir, &["--quiet", "fig4c", "fig7b", "fig3a"], threads)
            .success()
            .stdout("");
    }
    for id in ["fig4c", "fig7b", "fig3a"] {
        for entry in fs::read_dir(one.join(id)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "csv" || e == "svg") {
                let other = two.join(id).join(path.file_name().unwrap());
                assert_eq!(
                    fs::read(&path).unwrap(),
                    fs::read(&other).unwrap(),
                    "{} differs",
                    path.display()
                );
            }
        }
    }
    assert_eq!(
        fs::read(one.join("claims.json")).unwrap(),
        fs::read(two.join("claims.json")).unwrap()
    );
}

#[test]
fn one_figure_alone_and_bad_requests() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    reproduce(&out, &["fig3b", "-q"], "2").success();
    assert!(out.join("fig3b/fig3b.png").exists());
    assert!(!out.join("fig5a").exists());
    // A second run into the same directory is refused without --force.
    reproduce(&out, &["fig3b"], "2")
        .failure()
        .code(2)
        .stderr(predicate::str::contains("refusing to overwrite results"));
    reproduce(&out, &["fig3b", "--force", "-q"], "2").success();
    reproduce(&tmp.path().join("x"), &["fig99"], "2")
        .failure()
        .code(2)
        .stderr(predicate::str::contains(
            "unknown figure `fig99`: expected one of fig3a, fig3b",
        ));
    reproduce(&tmp.path().join("y"), &["--set", "fig7_window=-3"], "2")
        .failure()
        .code(2)
        .stderr(predicate::str::contains(
            "fig7_window = -3 is not allowed: must be a number in (0, 1000000]",
        ));
    reproduce(&tmp.path().join("z"), &["--set", "nonsense"], "2")
        .failure()
        .code(2)
        .stderr(predicate::str::contains("write --set name=value"));
}

/// `reproduce --set` refuses, before any work starts, every value a figure could not run
/// with: exit 2, naming the parameter, the value and the range.
#[test]
fn set_values_are_checked_against_their_ranges_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str)] = &[
        // Reached a simulation and panicked (a ParamError unwrapped in figure code).
        (
            "fig5_amplitude=inf",
            "fig5_amplitude = inf is not allowed: must be a number in (0, 1000000]",
        ),
        (
            "gamma_fb=0",
            "gamma_fb = 0 is not allowed: must be a number in (0, 100]",
        ),
        (
            "fig5b_gamma_fb=0",
            "fig5b_gamma_fb = 0 is not allowed: must be a number in (0, 100]",
        ),
        // Grids with no upper bound.
        (
            "fig5_points=100000000000",
            "fig5_points = 100000000000 is not allowed: must be a whole number in [2, 1000000]",
        ),
        (
            "fig4c_zeta_step=1e-9",
            "fig4c_zeta_step = 1e-9 is not allowed: the figure's grid would be",
        ),
        // A duration that implies more steps than `run` allows.
        (
            "fig4_t_end=1e6 --set dt=1e-7",
            "fig4_t_end = 1000000.0 is not allowed: the longest run would take",
        ),
        (
            "scheme=foo",
            "scheme = foo is not allowed: must be one of euler, symplectic, exact",
        ),
        (
            "fig7_tail_fraction=nan",
            "fig7_tail_fraction = nan is not allowed: must be a number in (0, 1]",
        ),
    ];
    for (k, (set, message)) in cases.iter().enumerate() {
        let mut args = vec!["--quiet"];
        for part in set.split(" --set ") {
            args.push("--set");
            args.push(part);
        }
        let out = tmp.path().join(format!("case{k}"));
        larvamech()
            .arg("reproduce")
            .arg("--out")
            .arg(&out)
            .args(&args)
            .timeout(std::time::Duration::from_secs(30))
            .assert()
            .failure()
            .code(2)
            .stderr(predicate::str::contains(*message));
        assert!(!out.exists(), "{set}: nothing is written before the check");
    }
}

/// Two parameters set in an order where the first alone conflicts with the other's default
/// are accepted: the parameters are checked against each other once all are set.
#[test]
fn set_values_are_checked_against_each_other_once_all_are_set() {
    let tmp = tempfile::tempdir().unwrap();
    larvamech()
        .arg("reproduce")
        .arg("fig3b")
        .arg("--quiet")
        .arg("--out")
        .arg(tmp.path().join("ok"))
        .args([
            "--set",
            "fig5_omega_min=3",
            "--set",
            "fig5_omega_max=4",
            "--set",
            "fig3_t_end=5",
        ])
        .assert()
        .success();
}

/// `convergence` names its flags, and the value given.
#[test]
fn convergence_errors_name_the_flag_and_the_value_given() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["--dt-max", "1e-6"],
            "--dt-max = 1e-6 is not allowed: must be at least --dt-min = 1e-5",
        ),
        (
            &["--dt-min", "0"],
            "--dt-min = 0.0 is not allowed: must be a number in (0, 1]",
        ),
        (
            &["--t-end", "0.01"],
            "--t-end = 0.01 is not allowed: must be at least --dt-max = 0.1",
        ),
    ];
    for (k, (args, message)) in cases.iter().enumerate() {
        let out = tmp.path().join(format!("c{k}"));
        larvamech()
            .arg("convergence")
            .arg("--out")
            .arg(&out)
            .args(*args)
            .assert()
            .failure()
            .code(2)
            .stderr(predicate::str::contains(*message))
            .stderr(predicate::str::contains("convergence_").not());
    }
}
