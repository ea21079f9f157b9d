//! A crate outside the workspace (`tests/user-crate`) reads `ModelParams` and `RunSettings`
//! from JSON, keeps a `Simulation` in a `'static` struct, plugs in its own controller with
//! memory (a delayed reflex) and runs it: built and run here as a user would, offline, with the
//! dependencies already in the local registry cache.

use std::path::Path;
use std::process::Command;

#[test]
fn a_user_crate_outside_the_workspace_builds_and_runs() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let manifest = here.join("tests/user-crate/Cargo.toml");
    // Its own target directory, so that this build never waits for the lock of the one running
    // the tests; kept under the workspace's target/ so that a second run reuses it.
    let target = here.join("../../target/user-crate");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["run", "--quiet", "--offline", "--manifest-path"])
        .arg(&manifest)
        .env("CARGO_TARGET_DIR", &target)
        .env_remove("RUSTFLAGS")
        .output()
        .expect("cargo runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{stderr}");
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    assert_eq!(report["steps"], 60_000, "{report}");
    assert_eq!(report["termination"], "completed", "{report}");
    assert!(report["movements"].as_u64().unwrap() > 0, "{report}");
}
