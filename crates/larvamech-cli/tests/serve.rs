//! `larvamech serve` over loopback: the real binary, real HTTP requests.
//!
//! Each test starts its own server on a free port (`--port 0`; the port is read from the line
//! it prints) with the limits it needs, and kills it at the end.

mod common;

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Server {
    child: Child,
    url: String,
    stderr: Option<std::process::ChildStderr>,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start(args: &[&str]) -> Server {
    let mut child = Command::new(common::bin())
        .args(["serve", "--port", "0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line
        .trim()
        .strip_prefix("larvamech explorer listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .trim_end_matches('/')
        .to_string();
    let stderr = child.stderr.take();
    Server { child, url, stderr }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(120)))
        .build()
        .into()
}

/// `(status, content type, body)`.
fn send(method: &str, url: &str, content_type: Option<&str>, body: &str) -> (u16, String, String) {
    let a = agent();
    let result = match method {
        "GET" => a.get(url).call(),
        "DELETE" => a.delete(url).call(),
        _ => {
            let mut req = a.post(url);
            if let Some(ct) = content_type {
                req = req.header("Content-Type", ct);
            }
            req.send(body)
        }
    };
    let mut resp = result.expect("the server answers");
    let status = resp.status().as_u16();
    let ct = resp
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let text = resp
        .body_mut()
        .with_config()
        .limit(500_000_000)
        .read_to_string()
        .unwrap_or_default();
    (status, ct, text)
}

fn post_json(url: &str, body: &Value) -> (u16, Value) {
    let (status, ct, text) = send("POST", url, Some("application/json"), &body.to_string());
    assert!(ct.starts_with("application/json"), "{status} {ct}: {text}");
    (status, serde_json::from_str(&text).expect("JSON"))
}

fn example(name: &str) -> (String, Value) {
    let path = common::examples().join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let value: toml::Value = toml::from_str(&text).unwrap();
    (
        path.display().to_string(),
        serde_json::to_value(value).unwrap(),
    )
}

/// A short Fig. 6 run (feedback, friction, saturation): the JSON config and its TOML file.
fn short_fig6(t_end: f64) -> (tempfile::TempDir, std::path::PathBuf, Value) {
    let (_, mut config) = example("fig6_positive_feedback.toml");
    config["run"]["t_end"] = json!(t_end);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("config.toml");
    let as_toml: toml::Value = serde_json::from_value(config.clone()).unwrap();
    std::fs::write(&path, toml::to_string(&as_toml).unwrap()).unwrap();
    (dir, path, config)
}

#[test]
fn binds_to_loopback_by_default_and_serves_the_page() {
    let s = start(&[]);
    assert!(s.url.starts_with("http://127.0.0.1:"), "{}", s.url);
    let (status, ct, body) = send("GET", &format!("{}/", s.url), None, "");
    assert_eq!(status, 200);
    assert!(ct.starts_with("text/html"));
    assert!(body.contains("larvamech explorer"));
    for asset in ["/app.js", "/style.css", "/vendor/uPlot.iife.min.js"] {
        let (status, _, body) = send("GET", &format!("{}{asset}", s.url), None, "");
        assert_eq!(status, 200, "{asset}");
        assert!(body.len() > 1000, "{asset} is embedded whole");
    }
    let (status, ct, _) = send("GET", &format!("{}/nothing-here", s.url), None, "");
    assert_eq!((status, ct.starts_with("application/json")), (404, true));
    let meta: Value =
        serde_json::from_str(&send("GET", &format!("{}/api/meta", s.url), None, "").2).unwrap();
    assert!(
        meta["topologies"]
            .as_array()
            .unwrap()
            .contains(&json!("ring"))
    );
    assert_eq!(meta["presets"].as_array().unwrap().len(), 5);
}

#[test]
fn another_address_only_when_asked_and_with_a_warning() {
    let mut s = start(&["--bind", "0.0.0.0"]);
    // Requests still go to loopback only.
    let port = s.url.rsplit(':').next().unwrap().to_string();
    let (status, _, _) = send(
        "GET",
        &format!("http://127.0.0.1:{port}/api/meta"),
        None,
        "",
    );
    assert_eq!(status, 200);
    let _ = s.child.kill();
    let mut err = String::new();
    s.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(err.contains("warning: listening on 0.0.0.0"), "{err}");
}

#[test]
fn a_run_answers_with_the_summary_larvamech_run_writes() {
    let s = start(&[]);
    let (dir, path, config) = short_fig6(8.0);
    let (status, out) = post_json(&format!("{}/api/run", s.url), &config);
    assert_eq!(status, 200, "{out}");

    let out_dir = dir.path().join("out");
    let cli = Command::new(common::bin())
        .args([
            "run",
            path.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
            "-q",
        ])
        .status()
        .unwrap();
    assert!(cli.success());
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(
        out["summary"], written,
        "the API's summary is the CLI's summary.json"
    );

    // The samples are the trajectory file's rows, and the ledger at the last sample is the
    // summary's.
    let samples = &out["samples"];
    let n = written["samples"].as_u64().unwrap() as usize;
    assert_eq!(samples["t"].as_array().unwrap().len(), n);
    let csv = std::fs::read_to_string(out_dir.join("trajectory.csv")).unwrap();
    let last_row: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(samples["t"][n - 1].as_f64().unwrap(), last_row[0]);
    let x_last: Vec<f64> = serde_json::from_value(samples["x"][n - 1].clone()).unwrap();
    assert_eq!(x_last, last_row[1..12]);
    for key in [
        "kinetic",
        "elastic",
        "viscous",
        "friction",
        "muscle_work",
        "balance_error",
    ] {
        assert_eq!(out["energy"][key][n - 1], written["energy"][key], "{key}");
    }
    // Strain of segment j is x[head] - x[tail].
    let segments = out["segments"].as_array().unwrap();
    let strain = &samples["strain"][n - 1];
    for (j, seg) in segments.iter().enumerate() {
        let (tail, head) = (
            seg[0].as_u64().unwrap() as usize,
            seg[1].as_u64().unwrap() as usize,
        );
        let expected = x_last[head] - x_last[tail];
        assert!((strain[j].as_f64().unwrap() - expected).abs() < 1e-12);
    }

    // The downloads are the CLI's files, byte for byte.
    for name in [
        "summary.json",
        "trajectory.csv",
        "tensions.csv",
        "trajectory.npz",
    ] {
        let mut resp = agent()
            .post(&format!("{}/api/run/files/{name}", s.url))
            .header("Content-Type", "application/json")
            .send(config.to_string())
            .unwrap();
        assert_eq!(resp.status().as_u16(), 200, "{name}");
        let bytes = resp
            .body_mut()
            .with_config()
            .limit(100_000_000)
            .read_to_vec()
            .unwrap();
        assert_eq!(bytes, std::fs::read(out_dir.join(name)).unwrap(), "{name}");
    }
    let (status, _, toml_text) = send(
        "POST",
        &format!("{}/api/config/toml", s.url),
        Some("application/json"),
        &config.to_string(),
    );
    assert_eq!(status, 200);
    let back: toml::Value = toml::from_str(&toml_text).unwrap();
    assert_eq!(back["control"]["beta"].as_float(), Some(0.105));
}

#[test]
fn bad_input_is_a_400_naming_the_field_with_the_cli_message() {
    let s = start(&[]);
    let url = format!("{}/api/run", s.url);
    let (dir, path, mut config) = short_fig6(1.0);
    config["friction"]["gamma"] = json!(-1.0);
    let (status, err) = post_json(&url, &config);
    assert_eq!(status, 400);
    assert_eq!(err["field"], "friction.gamma");
    // The CLI says the same about the same file.
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("gamma = 0.9", "gamma = -1.0");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, text).unwrap();
    let cli = Command::new(common::bin())
        .args([
            "run",
            bad.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(cli.status.code(), Some(2));
    let cli_err = String::from_utf8_lossy(&cli.stderr);
    let message = err["error"].as_str().unwrap();
    assert!(message.contains("friction.gamma"), "{message}");
    assert!(cli_err.contains(message), "CLI: {cli_err}\nAPI: {message}");

    // Unknown keys, wrong types, missing combinations, bad drives.
    let cases = [
        (
            json!({"friction": {"gama": 0.5}}),
            "friction.gama",
            "unknown field",
        ),
        (
            json!({"body": {"nodes": "eleven"}}),
            "body.nodes",
            "invalid type",
        ),
        (
            json!({"control": {"kind": "feedback"}}),
            "control.kind",
            "control.beta is missing",
        ),
        (json!({"run": {"dt": 0.0}}), "run.dt", "run.dt"),
        (
            json!({"drive": [{"nodes": [99], "amplitude": 1.0, "omega": 1.0}]}),
            "drive[0].nodes",
            "drive[0].nodes",
        ),
    ];
    for (body, field, words) in cases {
        let (status, err) = post_json(&url, &body);
        assert_eq!(status, 400, "{body}: {err}");
        assert_eq!(err["field"], field, "{body}: {err}");
        assert!(
            err["error"].as_str().unwrap().contains(words),
            "{body}: {err}"
        );
    }

    // Not JSON, or not said to be JSON.
    let (status, _, text) = send("POST", &url, Some("application/json"), "{ not json");
    assert_eq!(status, 400, "{text}");
    assert!(text.contains("not valid JSON"));
    let (status, _, _) = send("POST", &url, Some("text/plain"), "{}");
    assert_eq!(status, 415);
    let (status, _, _) = send("POST", &url, None, "{}");
    assert_eq!(status, 415);
}

#[test]
fn requests_over_a_limit_are_refused_with_a_message() {
    let s = start(&[
        "--max-nodes",
        "40",
        "--max-steps",
        "100000",
        "--max-samples",
        "500",
        "--max-sweep-runs",
        "50",
        "--max-body",
        "10000",
    ]);
    let url = format!("{}/api/run", s.url);
    let cases = [
        (json!({"body": {"nodes": 41}}), "body.nodes", "--max-nodes"),
        (json!({"run": {"t_end": 200.0}}), "run.t_end", "--max-steps"),
        (
            json!({"run": {"t_end": 10.0, "record_every": 10}}),
            "run.record_every",
            "--max-samples",
        ),
    ];
    for (body, field, flag) in cases {
        let (status, err) = post_json(&url, &body);
        assert_eq!(status, 422, "{body}: {err}");
        assert_eq!(err["field"], field);
        assert!(err["error"].as_str().unwrap().contains(flag), "{err}");
    }
    // Within the limits the same body runs.
    let (status, _) = post_json(&url, &json!({"run": {"t_end": 10.0, "record_every": 100}}));
    assert_eq!(status, 200);

    let big = json!({ "initial": { "x": vec![0.0; 5000] } });
    let (status, err) = post_json(&url, &big);
    assert_eq!(status, 413, "{err}");
    assert!(err["error"].as_str().unwrap().contains("--max-body"));

    let sweep = json!({"run": {"t_end": 1.0}, "sweep": {"damping.zeta": {"start": 0.0, "stop": 1.0, "num": 1000000}, "friction.gamma_fb": {"start": 0.1, "stop": 1.0, "num": 1000000}}});
    let (status, err) = post_json(&format!("{}/api/sweep", s.url), &sweep);
    assert_eq!(status, 413, "{err}");
    assert!(
        err["error"]
            .as_str()
            .unwrap()
            .contains("1000000000000 runs"),
        "{err}"
    );
}

/// Reads a sweep's event stream to its end: `(event, data)` pairs.
fn events(url: &str, stop_after: Option<usize>) -> Vec<(String, Value)> {
    let resp = agent().get(url).call().unwrap();
    assert_eq!(resp.status().as_u16(), 200);
    let reader = BufReader::new(resp.into_body().into_reader());
    let mut out = Vec::new();
    let mut event = String::new();
    for line in reader.lines() {
        let line = line.unwrap();
        if let Some(e) = line.strip_prefix("event: ") {
            event = e.to_string();
        } else if let Some(d) = line.strip_prefix("data: ") {
            out.push((event.clone(), serde_json::from_str(d).unwrap()));
            if event == "done" || stop_after.is_some_and(|n| out.len() >= n) {
                break;
            }
        }
    }
    out
}

#[test]
fn a_sweep_streams_the_rows_larvamech_sweep_writes() {
    let s = start(&[]);
    let (dir, path, mut config) = short_fig6(5.0);
    // Written out by hand, so that the axes come in this order (not a map's sorted order).
    let axes = r#""sweep": {"friction.gamma_fb": [0.4, 0.9], "control.beta": {"start": 0.05, "stop": 0.2, "num": 3}}"#;
    let body = format!(
        "{}, {axes}}}",
        config.to_string().strip_suffix('}').unwrap()
    );
    let (status, ct, text) = send(
        "POST",
        &format!("{}/api/sweep", s.url),
        Some("application/json"),
        &body,
    );
    assert!(ct.starts_with("application/json"));
    let job: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(status, 202, "{job}");
    assert_eq!(job["runs"], 6);
    let id = job["id"].as_u64().unwrap();
    let evs = events(&format!("{}/api/sweep/{id}/events", s.url), None);
    let rows: Vec<&Value> = evs
        .iter()
        .filter(|(e, _)| e == "row")
        .map(|(_, d)| d)
        .collect();
    assert_eq!(rows.len(), 6);
    let (last, done) = evs.last().unwrap();
    assert_eq!(
        (last.as_str(), done["status"].as_str()),
        ("done", Some("completed"))
    );
    assert!(evs.iter().any(|(e, d)| e == "progress" && d["done"] == 6));
    let (code, _, body) = send("GET", &format!("{}/api/sweep/{id}", s.url), None, "");
    assert_eq!(code, 200, "{body}");
    let status: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(
        status,
        json!({"id": id, "status": "completed", "done": 6, "total": 6, "error": null})
    );

    // The same sweep through `larvamech sweep`: the same table, byte for byte.
    let file = dir.path().join("sweep.toml");
    let sweep_table = "\n[sweep]\n\"friction.gamma_fb\" = [0.4, 0.9]\n\"control.beta\" = { start = 0.05, stop = 0.2, num = 3 }\n";
    std::fs::write(&file, std::fs::read_to_string(&path).unwrap() + sweep_table).unwrap();
    let out = dir.path().join("sweep-out");
    assert!(
        Command::new(common::bin())
            .args([
                "sweep",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "-q"
            ])
            .status()
            .unwrap()
            .success()
    );
    let cli_csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let (status, _, api_csv) = send(
        "GET",
        &format!("{}/api/sweep/{id}/runs.csv", s.url),
        None,
        "",
    );
    assert_eq!(status, 200);
    assert_eq!(api_csv, cli_csv);
    // Each row event is that CSV row.
    let first_row: Vec<&str> = cli_csv.lines().nth(1).unwrap().split(',').collect();
    let header: Vec<&str> = cli_csv.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "centre_of_mass_displacement")
        .unwrap();
    assert_eq!(
        rows[0]["centre_of_mass_displacement"].as_f64().unwrap(),
        first_row[col].parse::<f64>().unwrap()
    );
    assert_eq!(rows[0]["run"], 0);

    // A sweep with a bad run is refused before any starts, naming the run and the field.
    config["sweep"] = json!({ "damping.zeta": [0.0, -1.0] });
    let (status, err) = post_json(&format!("{}/api/sweep", s.url), &config);
    assert_eq!(status, 400, "{err}");
    assert_eq!(err["field"], "damping.zeta");
    assert!(
        err["error"]
            .as_str()
            .unwrap()
            .contains("in run 1 of the sweep"),
        "{err}"
    );
    config["sweep"] = json!({ "damping.zeta": [] });
    let (status, err) = post_json(&format!("{}/api/sweep", s.url), &config);
    assert_eq!(
        (status, err["field"].as_str()),
        (400, Some("sweep")),
        "{err}"
    );
}

/// A sweep big enough to be cancelled while it runs.
fn long_sweep() -> Value {
    json!({
        "initial": { "x": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0] },
        "control": { "kind": "feedback", "beta": 0.105, "d": 0.1 },
        "run": { "t_end": 200.0 },
        "sweep": { "damping.zeta": { "start": 0.0, "stop": 0.1, "num": 1000 } },
    })
}

#[test]
fn delete_cancels_a_sweep_and_so_does_its_client_going_away() {
    let s = start(&[]);
    let sweeps = format!("{}/api/sweep", s.url);
    let (status, job) = post_json(&sweeps, &long_sweep());
    assert_eq!(status, 202, "{job}");
    let id = job["id"].as_u64().unwrap();
    let started = Instant::now();
    let (status, _, body) = send("DELETE", &format!("{sweeps}/{id}"), None, "");
    assert_eq!(status, 200, "{body}");
    let evs = events(&format!("{sweeps}/{id}/events"), None);
    let (_, done) = evs.last().unwrap();
    assert_eq!(done["status"], "cancelled");
    assert!(done["done"].as_u64().unwrap() < 1000);
    assert!(started.elapsed() < Duration::from_secs(30));
    let (status, _, _) = send("DELETE", &format!("{sweeps}/999999"), None, "");
    assert_eq!(status, 404);

    // The only listener reads the first event and goes away: the job is cancelled.
    let (_, job) = post_json(&sweeps, &long_sweep());
    let id = job["id"].as_u64().unwrap();
    let first = events(&format!("{sweeps}/{id}/events"), Some(1));
    assert_eq!(first[0].0, "progress");
    // Asked without listening: a new listener opened before the server has seen the first one
    // go would keep the sweep alive (it is the last to leave that cancels).
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        let (code, _, body) = send("GET", &format!("{sweeps}/{id}"), None, "");
        assert_eq!(code, 200, "{body}");
        let status: Value = serde_json::from_str(&body).unwrap();
        if status["status"] != "running" {
            break status;
        }
        assert!(
            Instant::now() < deadline,
            "the sweep was not cancelled: {status}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(status["status"], "cancelled", "{status}");
    assert!(status["done"].as_u64().unwrap() < 1000, "{status}");
    assert_eq!(status["total"], 1000, "{status}");
    // A new listener sees how it ended.
    let evs = events(&format!("{sweeps}/{id}/events"), None);
    let (event, done) = evs.last().unwrap();
    assert_eq!(event, "done");
    assert_eq!(done["status"], "cancelled");
    assert_eq!(done["done"], status["done"]);
    let (code, _, _) = send("GET", &format!("{sweeps}/999999"), None, "");
    assert_eq!(code, 404);
}

/// Posts a run and gives up after `millis`: panics unless it timed out (so it was running).
fn abandoned_run(url: &str, body: &Value, millis: u64) {
    let a: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_millis(millis)))
        .build()
        .into();
    match a
        .post(url)
        .header("Content-Type", "application/json")
        .send(body.to_string())
    {
        Ok(resp) => panic!("the long run answered {}", resp.status()),
        Err(ureq::Error::Timeout(_)) => {}
        Err(e) => panic!("the long run failed: {e}"),
    }
}

#[test]
fn a_run_whose_client_goes_away_frees_its_slot() {
    let s = start(&[
        "--max-jobs",
        "1",
        "--max-queue",
        "1",
        "--max-steps",
        "10000000000",
        "--max-samples",
        "100000000",
    ]);
    let url = format!("{}/api/run", s.url);
    // A run of minutes (10^10 steps: the compact path takes 20-30 ns a step, so 10^8 would be
    // over in seconds), abandoned after half a second.
    let long = json!({"run": {"t_end": 1.0e7, "record_every": 10000000}});
    abandoned_run(&url, &long, 500);
    // The next run gets the slot at once: the abandoned one stopped.
    let started = Instant::now();
    let (status, _) = post_json(&url, &json!({"run": {"t_end": 1.0}}));
    assert_eq!(status, 200);
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "{:?}",
        started.elapsed()
    );
}

#[test]
fn a_cancelled_sweep_frees_its_slot_at_once_not_after_its_chunk() {
    let s = start(&[
        "--max-jobs",
        "1",
        "--max-steps",
        "10000000000",
        "--max-sweep-work",
        "1e12",
    ]);
    let sweeps = format!("{}/api/sweep", s.url);
    // One chunk of two runs of 10^10 steps each (minutes of work): a cancel that waited for the
    // chunk to end would hold the only slot that long.
    let long = json!({
        "run": { "t_end": 1.0e7 },
        "sweep": { "damping.zeta": [0.0, 0.1] },
    });
    let (status, job) = post_json(&sweeps, &long);
    assert_eq!(status, 202, "{job}");
    let id = job["id"].as_u64().unwrap();
    events(&format!("{sweeps}/{id}/events"), Some(1));
    std::thread::sleep(Duration::from_millis(500));
    let (status, _, body) = send("DELETE", &format!("{sweeps}/{id}"), None, "");
    assert_eq!(status, 200, "{body}");
    // The next job gets the slot at once: the chunk's runs stopped.
    let started = Instant::now();
    let (status, _) = post_json(
        &format!("{}/api/run", s.url),
        &json!({"run": {"t_end": 1.0}}),
    );
    assert_eq!(status, 200);
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "{:?}",
        started.elapsed()
    );
    let evs = events(&format!("{sweeps}/{id}/events"), None);
    let (_, done) = evs.last().unwrap();
    assert_eq!(
        (done["status"].as_str(), done["done"].as_u64()),
        (Some("cancelled"), Some(0))
    );
}

#[test]
fn a_full_queue_is_a_503_and_a_flood_of_bad_requests_is_survived() {
    let s = start(&[
        "--max-jobs",
        "1",
        "--max-queue",
        "0",
        "--max-steps",
        "10000000000",
        "--max-samples",
        "100000000",
    ]);
    let url = format!("{}/api/run", s.url);
    let long = json!({"run": {"t_end": 1.0e7, "record_every": 10000000}});
    let busy = std::thread::spawn({
        let url = url.clone();
        move || abandoned_run(&url, &long, 3000)
    });
    // Once the long run holds the only slot, the next job is refused.
    std::thread::sleep(Duration::from_millis(800));
    let (status, err) = post_json(&url, &json!({"run": {"t_end": 1.0}}));
    assert_eq!(status, 503, "{err}");
    assert!(err["error"].as_str().unwrap().contains("busy"));
    busy.join().unwrap();

    // A bounded flood of malformed requests: every one refused cleanly, quickly.
    let bad: [(&str, Option<&str>, &str); 5] = [
        ("/api/run", Some("application/json"), "{\"body\": "),
        ("/api/run", Some("application/json"), "[1, 2, 3]"),
        ("/api/run", Some("text/plain"), "nodes = 11"),
        ("/api/sweep", Some("application/json"), "{\"sweep\": 5}"),
        ("/api/sweep/abc/events", None, ""),
    ];
    let started = Instant::now();
    for k in 0..400 {
        let (path, ct, body) = bad[k % bad.len()];
        let method = if path.ends_with("events") {
            "GET"
        } else {
            "POST"
        };
        let (status, _, _) = send(method, &format!("{}{path}", s.url), ct, body);
        assert!((400..500).contains(&status), "{path}: {status}");
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the flood took too long"
        );
    }
    let (status, _, _) = send("GET", &format!("{}/api/meta", s.url), None, "");
    assert_eq!(status, 200, "still answering");
}
