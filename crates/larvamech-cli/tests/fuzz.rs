//! A fuzz harness on stable Rust: generated and mutated config files, sweep files and random
//! bytes, each run through the real `larvamech` binary. Every case must either succeed (exit 0,
//! or 3 for a run that diverges) or be refused with exit 2 and a message; never panic (101), be
//! killed by a signal (an abort, a stack overflow) or run past its time (killed, and failed).
//!
//! The number of cases per property is `LARVAMECH_FUZZ_CASES` (default 24, so that the whole
//! file takes well under a minute on two cores); run it longer with, e.g.,
//! `LARVAMECH_FUZZ_CASES=2000 cargo test -p larvamech-cli --test fuzz --release`.
//! `LARVAMECH_FUZZ_TIMEOUT` is the limit per case in seconds (default 20: the CI machine is
//! shared). A failing case is printed, shrunk, with the file's text.

mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config as RunnerConfig, TestCaseError};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn cases() -> u32 {
    std::env::var("LARVAMECH_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(24)
}

fn runner() -> RunnerConfig {
    RunnerConfig {
        cases: cases(),
        // Shrinking runs the binary again per step: keep it short.
        max_shrink_iters: 64,
        failure_persistence: None,
        ..RunnerConfig::default()
    }
}

fn timeout() -> Duration {
    Duration::from_secs(
        std::env::var("LARVAMECH_FUZZ_TIMEOUT")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(20),
    )
}

/// How a case ended.
struct Outcome {
    code: Option<i32>,
    stderr: String,
    timed_out: bool,
}

/// Runs the binary with `args` in `dir`, killing it after the time limit.
fn run_bin(dir: &Path, args: &[&str]) -> Outcome {
    let mut child = Command::new(common::bin())
        .args(args)
        .current_dir(dir)
        .env("RAYON_NUM_THREADS", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let mut stderr = child.stderr.take().expect("piped");
    // Read stderr on a thread, so that a long message cannot block the child.
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut text);
        text
    });
    let start = Instant::now();
    let mut timed_out = false;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if start.elapsed() > timeout() {
            timed_out = true;
            let _ = child.kill();
            break child.wait().expect("wait");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code: status.code(),
        stderr: reader.join().unwrap_or_default(),
        timed_out,
    }
}

/// The property every case must have. `long_run_ok`: a case killed at the time limit passes
/// if it got past validation (its output directory exists), i.e. it is a valid, long run (a
/// mutation can make a time step tiny), not a hang in reading or checking input.
fn check(
    outcome: &Outcome,
    out: &Path,
    long_run_ok: bool,
    input: &str,
) -> Result<(), TestCaseError> {
    let shown = || {
        let mut s: String = input.chars().take(2000).collect();
        if input.len() > s.len() {
            s.push('…');
        }
        s
    };
    if outcome.timed_out {
        if long_run_ok && out.exists() {
            return Ok(());
        }
        return Err(TestCaseError::fail(format!(
            "still running after {:?} (killed): input\n{}",
            timeout(),
            shown()
        )));
    }
    match outcome.code {
        Some(0) | Some(3) => Ok(()),
        Some(2) => {
            let message = outcome.stderr.trim();
            if message.is_empty() {
                return Err(TestCaseError::fail(format!(
                    "exit 2 without a message: input\n{}",
                    shown()
                )));
            }
            if message.contains("panicked") || message.contains("RUST_BACKTRACE") {
                return Err(TestCaseError::fail(format!(
                    "a panic message with exit 2:\n{message}\ninput\n{}",
                    shown()
                )));
            }
            if message.len() > 20_000 {
                return Err(TestCaseError::fail(format!(
                    "a {}-byte error message (long inputs must be excerpted): input\n{}",
                    message.len(),
                    shown()
                )));
            }
            Ok(())
        }
        other => Err(TestCaseError::fail(format!(
            "exit {other:?} (101 is a panic, None a signal such as an abort):\n{}\ninput\n{}",
            outcome.stderr.chars().take(4000).collect::<String>(),
            shown()
        ))),
    }
}

/// Numbers a careless or hostile user might write, as TOML text.
fn hostile_number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("-1".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("5e-324".to_string()),
        Just("9223372036854775807".to_string()),
        Just("-9223372036854775808".to_string()),
        Just("1e-300".to_string()),
        (-1e3f64..1e3).prop_map(|v| format!("{v:?}")),
        (-20i64..40).prop_map(|v| v.to_string()),
    ]
}

/// Any TOML value, often of the wrong type, sometimes huge or deeply nested.
fn hostile_value() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => hostile_number(),
        1 => Just("\"\"".to_string()),
        1 => "[a-z]{0,12}".prop_map(|s| format!("\"{s}\"")),
        1 => (1usize..100_000).prop_map(|n| format!("\"{}\"", "x".repeat(n))),
        1 => Just("true".to_string()),
        1 => Just("[]".to_string()),
        1 => prop::collection::vec(hostile_number(), 0..15).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => (1usize..300_000).prop_map(|n| format!("[{}]", vec!["0.5"; n].join(","))),
        1 => (1usize..3000).prop_map(|d| format!("{}1{}", "[".repeat(d), "]".repeat(d))),
        1 => (1usize..3000).prop_map(|d| format!("{}1{}", "{a = ".repeat(d), "}".repeat(d))),
        1 => Just("{}".to_string()),
        1 => Just("1979-05-27T07:32:00Z".to_string()),
    ]
}

/// A value for a key that is usually right and sometimes hostile, keeping valid runs short:
/// the time step and duration are hostile only in ways that are refused.
fn run_table() -> impl Strategy<Value = String> {
    let dt = prop_oneof![
        3 => Just("1e-3".to_string()),
        1 => Just("0.05".to_string()),
        1 => prop_oneof![
            Just("0".to_string()), Just("-1e-3".to_string()), Just("nan".to_string()),
            Just("inf".to_string()), Just("\"fast\"".to_string()), Just("[]".to_string()),
            Just("1e308".to_string()), Just("5".to_string()),
        ],
    ];
    let t_end = prop_oneof![
        3 => Just("0.5".to_string()),
        1 => Just("0".to_string()),
        1 => prop_oneof![
            Just("-1".to_string()), Just("nan".to_string()), Just("inf".to_string()),
            Just("1e308".to_string()), Just("true".to_string()), Just("1e-3".to_string()),
        ],
    ];
    let scheme = prop_oneof![
        Just("\"symplectic\"".to_string()),
        Just("\"euler\"".to_string()),
        Just("\"exact\"".to_string()),
        Just("\"rk4\"".to_string()),
        Just("3".to_string()),
    ];
    let record = prop_oneof![
        Just("10".to_string()),
        Just("1".to_string()),
        Just("0".to_string()),
        Just("-5".to_string()),
        Just("18446744073709551615".to_string()),
        Just("1.5".to_string()),
    ];
    (dt, t_end, scheme, record, any::<bool>(), prop::option::of(hostile_value())).prop_map(
        |(dt, t_end, scheme, record, rest, extra)| {
            let mut s = format!(
                "[run]\ndt = {dt}\nt_end = {t_end}\nscheme = {scheme}\nrecord_every = {record}\nmax_events = 100000\n"
            );
            if rest {
                s.push_str("stop_at_rest = true\n");
            }
            if let Some(v) = extra {
                s.push_str(&format!("bogus = {v}\n"));
            }
            s
        },
    )
}

/// A whole config: each table present or not, each value right or hostile.
fn config() -> impl Strategy<Value = String> {
    let nodes = prop_oneof![
        4 => Just("11".to_string()),
        1 => (0i64..40).prop_map(|n| n.to_string()),
        1 => prop_oneof![
            Just("1000001".to_string()), Just("-3".to_string()), Just("1e18".to_string()),
            Just("18446744073709551615".to_string()), Just("\"eleven\"".to_string()),
            Just("2.5".to_string()),
        ],
    ];
    let topology = prop_oneof![
        Just("\"ring\"".to_string()),
        Just("\"open\"".to_string()),
        Just("\"rigid\"".to_string()),
        Just("\"ring-passive-link\"".to_string()),
        Just("\"möbius\"".to_string()),
        hostile_value(),
    ];
    let body = (nodes, topology, prop::option::of(hostile_value())).prop_map(|(n, t, pinned)| {
        let mut s = format!("[body]\nnodes = {n}\ntopology = {t}\n");
        if let Some(p) = pinned {
            s.push_str(&format!("pinned = {p}\n"));
        }
        s
    });
    let pick = || prop_oneof![3 => Just(None), 1 => hostile_value().prop_map(Some)];
    let friction = (pick(), pick(), pick()).prop_map(|(g, fb, ks)| {
        let mut s = "[friction]\n".to_string();
        for (k, v) in [("gamma", g), ("gamma_fb", fb), ("gamma_ks", ks)] {
            s.push_str(&format!("{k} = {}\n", v.unwrap_or_else(|| "0.5".into())));
        }
        s
    });
    let initial = prop_oneof![
        Just(
            "[initial]\nx = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]\n".to_string()
        ),
        hostile_value().prop_map(|v| format!("[initial]\nx = {v}\n")),
        hostile_value().prop_map(|v| format!("[initial]\nv = {v}\n")),
    ];
    let control = prop_oneof![
        Just(String::new()),
        Just("[control]\nkind = \"feedback\"\nbeta = 0.105\nd = 0.1\n".to_string()),
        (hostile_value(), hostile_value())
            .prop_map(|(b, d)| format!("[control]\nkind = \"feedback\"\nbeta = {b}\nd = {d}\n")),
        hostile_value().prop_map(|k| format!("[control]\nkind = {k}\n")),
    ];
    let drive = prop_oneof![
        3 => Just(String::new()),
        1 => (hostile_value(), hostile_value(), hostile_value()).prop_map(|(n, a, w)| {
            format!("[[drive]]\nnodes = {n}\namplitude = {a}\nomega = {w}\n")
        }),
        1 => Just("[[drive]]\nnodes = [3]\namplitude = 0.1\nomega = 1.0\nphase = 0.5\n".to_string()),
    ];
    let dimensional = prop_oneof![
        4 => Just(String::new()),
        1 => prop::collection::vec(hostile_number(), 8).prop_map(|v| {
            let keys = ["m", "k", "eta", "mu", "g", "b", "mu_fb", "mu_ks"];
            let mut s = "[dimensional]\n".to_string();
            for (k, x) in keys.iter().zip(v) {
                s.push_str(&format!("{k} = {x}\n"));
            }
            s
        }),
    ];
    (
        body,
        prop::option::of(friction),
        initial,
        control,
        drive,
        dimensional,
        run_table(),
    )
        .prop_map(|(b, f, i, c, d, dim, r)| {
            format!("{b}{}{i}{c}{d}{dim}{r}", f.unwrap_or_default())
        })
}

/// A small valid base, to which a hostile [sweep] table is added.
const SWEEP_BASE: &str = "[initial]\nx = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]\n[run]\ndt = 1e-3\nt_end = 0.2\n";

fn sweep_table() -> impl Strategy<Value = String> {
    let key = prop_oneof![
        Just("\"damping.zeta\"".to_string()),
        Just("\"friction.gamma_fb\"".to_string()),
        Just("\"body.nodes\"".to_string()),
        Just("\"run.scheme\"".to_string()),
        Just("\"initial.x[10]\"".to_string()),
        Just("\"initial.x[99]\"".to_string()),
        Just("\"drive[0].amplitude\"".to_string()),
        Just("\"run.dt.deeper\"".to_string()),
        Just("\"x[\"".to_string()),
        Just("\"\"".to_string()),
        Just("\"...\"".to_string()),
        "[a-z.\\[\\]0-9]{1,20}".prop_map(|s| format!("\"{s}\"")),
    ];
    let range = (
        hostile_number(),
        hostile_number(),
        prop_oneof![
            Just("3".to_string()),
            Just("0".to_string()),
            Just("-1".to_string()),
            Just("10000001".to_string()),
            Just("9223372036854775807".to_string()),
            Just("2.5".to_string()),
            Just("\"two\"".to_string()),
        ],
        prop_oneof![
            Just(String::new()),
            Just(", scale = \"log\"".to_string()),
            Just(", scale = \"cubic\"".to_string()),
            Just(", extra = 1".to_string()),
        ],
    )
        .prop_map(|(a, b, n, scale)| format!("{{ start = {a}, stop = {b}, num = {n}{scale} }}"));
    let values = prop_oneof![
        2 => prop::collection::vec(hostile_number(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
        2 => range,
        1 => hostile_value(),
        1 => Just("[\"symplectic\", \"euler\", \"nope\"]".to_string()),
    ];
    let mode = prop_oneof![
        3 => Just(String::new()),
        1 => Just("mode = \"zip\"\n".to_string()),
        1 => hostile_value().prop_map(|m| format!("mode = {m}\n")),
    ];
    (mode, prop::collection::vec((key, values), 0..4)).prop_map(|(mode, axes)| {
        let mut s = format!("{SWEEP_BASE}[sweep]\n{mode}");
        for (k, v) in axes {
            s.push_str(&format!("{k} = {v}\n"));
        }
        s
    })
}

/// An example file with its duration cut short, then mutated byte-wise.
fn mutated_example() -> impl Strategy<Value = Vec<u8>> {
    let examples = common::examples();
    let mut texts: Vec<Vec<u8>> = std::fs::read_dir(&examples)
        .expect("examples/")
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "toml"))
        .map(|e| {
            std::fs::read_to_string(e.path())
                .expect("an example")
                .replace("t_end = 60.0", "t_end = 0.5")
                .replace("t_end = 40.0", "t_end = 0.5")
                .into_bytes()
        })
        .collect();
    texts.sort();
    let edit = prop_oneof![
        (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, b)| (0u8, i, b, 0usize)),
        (any::<prop::sample::Index>(), 1usize..200).prop_map(|(i, n)| (1u8, i, 0u8, n)),
        (any::<prop::sample::Index>(), 0usize..8).prop_map(|(i, k)| (2u8, i, 0u8, k)),
    ];
    (
        prop::sample::select(texts),
        prop::collection::vec(edit, 1..6),
    )
        .prop_map(|(mut text, edits)| {
            const TOKENS: [&str; 8] = ["nan", "-", "[", "]", "=", "\"", "\n[run]\n", "1e999"];
            for (kind, at, byte, n) in edits {
                if text.is_empty() {
                    break;
                }
                let i = at.index(text.len());
                match kind {
                    0 => text[i] = byte,
                    1 => {
                        let end = (i + n).min(text.len());
                        text.drain(i..end);
                    }
                    _ => {
                        let token = TOKENS[n % TOKENS.len()].as_bytes();
                        text.splice(i..i, token.iter().copied());
                    }
                }
            }
            text
        })
}

/// Writes `bytes` as a file and runs `command FILE --out out` on it.
fn case(command: &str, bytes: &[u8], long_run_ok: bool) -> Result<(), TestCaseError> {
    let tmp = tempfile::tempdir().expect("a temporary directory");
    std::fs::write(tmp.path().join("input.toml"), bytes).expect("write the input");
    let outcome = run_bin(tmp.path(), &[command, "input.toml", "--out", "out", "-q"]);
    check(
        &outcome,
        &tmp.path().join("out"),
        long_run_ok,
        &String::from_utf8_lossy(bytes),
    )
}

proptest! {
    #![proptest_config(runner())]

    #[test]
    fn generated_configs_are_run_or_refused(text in config()) {
        case("run", text.as_bytes(), false)?;
    }

    #[test]
    fn generated_sweeps_are_run_or_refused(text in sweep_table()) {
        // A generated axis may be a valid list of 300,000 values: a sweep that long is work,
        // not a hang, once it has started writing its output.
        case("sweep", text.as_bytes(), true)?;
    }

    #[test]
    fn mutated_examples_are_run_or_refused(bytes in mutated_example(), sweep in any::<bool>()) {
        case(if sweep { "sweep" } else { "run" }, &bytes, true)?;
    }

    #[test]
    fn random_bytes_are_refused(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        case("run", &bytes, false)?;
        case("sweep", &bytes, false)?;
    }

    #[test]
    fn modes_arguments_are_answered_or_refused(
        nodes in prop_oneof![0usize..40, Just(2001usize), Just(usize::MAX)],
        topology in prop_oneof![Just("ring"), Just("open"), Just("rigid"), Just("ring-passive-link"), Just("loop")],
        pinned in prop::collection::vec(0usize..45, 0..45),
    ) {
        let tmp = tempfile::tempdir().expect("a temporary directory");
        let nodes = nodes.to_string();
        let pinned: Vec<String> = pinned.iter().map(|p| p.to_string()).collect();
        let pinned = pinned.join(",");
        let mut args = vec!["modes", "--json", "--nodes", &nodes, "--topology", topology];
        if !pinned.is_empty() {
            args.extend(["--pinned", &pinned]);
        }
        let outcome = run_bin(tmp.path(), &args);
        check(&outcome, &tmp.path().join("out"), false, &args.join(" "))?;
    }
}
