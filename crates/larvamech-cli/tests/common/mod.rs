//! What every test file of the `larvamech` binary needs: the binary, the examples, files in a
//! temporary directory, and the temporaries our writers leave if something goes wrong.

// Each test target is its own crate and uses a subset of these.
#![allow(dead_code)]

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

/// The path of the `larvamech` binary cargo built for these tests.
pub fn bin() -> PathBuf {
    assert_cmd::cargo::cargo_bin("larvamech")
}

/// The `larvamech` binary, to run as a user would.
pub fn larvamech() -> Command {
    Command::new(bin())
}

/// The repository's `examples/`.
pub fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path
}

/// The stderr of a finished command, as text.
pub fn stderr_of(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8(a.get_output().stderr.clone()).unwrap()
}

/// Every temporary of ours (`.larvamech-tmp-*`) under `dir`, in any subdirectory.
pub fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).into_iter().flatten().flatten() {
            let path = e.path();
            if path.is_dir() {
                stack.push(path);
            } else if e
                .file_name()
                .to_string_lossy()
                .starts_with(".larvamech-tmp-")
            {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}
