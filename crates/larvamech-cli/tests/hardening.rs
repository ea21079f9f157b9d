//! Faults a user meets: a full disk, an unwritable directory, files of a killed process, a
//! resumed table that is not this sweep's, a huge line in a config, result file modes.

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

fn larvamech() -> Command {
    Command::cargo_bin("larvamech").unwrap()
}

const SHORT: &str = r#"
[friction]
gamma = 0.9
gamma_fb = 0.4
gamma_ks = 0.1
[initial]
x = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]
[run]
dt = 1e-3
t_end = 2.0
record_every = 1
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path
}

fn stderr_of(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8(a.get_output().stderr.clone()).unwrap()
}

/// Names in `dir` that are temporaries of ours.
fn temporaries(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(".larvamech-tmp-"))
                .collect()
        })
        .unwrap_or_default()
}

/// A size-limited tmpfs, unmounted on drop; `None` where mounting is not allowed.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, options: &str) -> Option<Tmpfs> {
        fs::create_dir_all(at).ok()?;
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(at)
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Tmpfs(at.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

fn assert_one_disk_full_message(stderr: &str, file_hint: &str) {
    assert!(stderr.contains("no space left on device"), "{stderr}");
    assert!(stderr.contains(file_hint), "{stderr}");
    assert!(
        !stderr.contains("ZipWriter"),
        "a library's debug line: {stderr}"
    );
    assert!(!stderr.contains("Os {"), "a raw error: {stderr}");
    assert_eq!(
        stderr.matches("no space left on device").count(),
        1,
        "reported more than once: {stderr}"
    );
}

#[test]
fn a_full_disk_gives_one_message_naming_the_file_and_leaves_no_half_file() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "c.toml", SHORT);
    // Injected: the archive fails part-way (the zip writer then finishes itself on drop).
    let out = tmp.path().join("out");
    let a = larvamech()
        .args(["run"])
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .env("LARVAMECH_TEST_FAULT", "enospc:trajectory.npz:5000")
        .assert()
        .code(2);
    assert_one_disk_full_message(&stderr_of(&a), "trajectory.npz");
    assert!(!out.join("trajectory.npz").exists());
    assert!(
        !out.join("summary.json").exists(),
        "an incomplete run has no summary"
    );
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));

    // A real full disk, where this machine lets us mount one.
    let Some(small) = Tmpfs::mount(&tmp.path().join("small"), "size=96k") else {
        eprintln!("cannot mount a tmpfs here: the injected fault above stands in for it");
        return;
    };
    let out = small.0.join("out");
    let a = larvamech()
        .args(["run"])
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .code(2);
    assert_one_disk_full_message(&stderr_of(&a), &out.display().to_string());
    assert!(!out.join("summary.json").exists());
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));

    // A sweep keeping a trajectory per run: one message, not one per file.
    let sweep = write(
        tmp.path(),
        "s.toml",
        &format!("{SHORT}\n[sweep]\n\"damping.zeta\" = [0.0, 0.1, 0.2, 0.3]\n"),
    );
    let out = small.0.join("sweep");
    let a = larvamech()
        .args(["sweep", "-q", "--keep-trajectories"])
        .arg(&sweep)
        .arg("--out")
        .arg(&out)
        .env("RAYON_NUM_THREADS", "2")
        .assert()
        .code(2);
    let stderr = stderr_of(&a);
    assert_one_disk_full_message(&stderr, &out.display().to_string());
    assert!(temporaries(&out).is_empty());
    assert!(temporaries(&out.join("trajectories")).is_empty());
}

#[test]
fn an_unwritable_output_directory_is_refused_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "c.toml", SHORT);
    // Root ignores permission bits: a path under a regular file cannot be created by anyone.
    let file = write(tmp.path(), "plain", "");
    let a = larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(file.join("out"))
        .assert()
        .code(2);
    let stderr = stderr_of(&a);
    assert!(
        stderr.contains("cannot create the output directory"),
        "{stderr}"
    );
    assert!(stderr.contains("not a directory"), "{stderr}");

    if let Some(ro) = Tmpfs::mount(&tmp.path().join("ro"), "ro,size=64k") {
        let a = larvamech()
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(ro.0.join("out"))
            .assert()
            .code(2);
        assert!(
            stderr_of(&a).contains("read-only file system"),
            "{}",
            stderr_of(&a)
        );
    }
}

#[cfg(unix)]
#[test]
fn result_files_get_the_mode_the_umask_gives() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "c.toml", SHORT);
    let out = tmp.path().join("out");
    let bin = assert_cmd::cargo::cargo_bin("larvamech");
    for (umask, mode) in [("022", 0o644), ("077", 0o600)] {
        let status = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!(
                "umask {umask} && exec \"$0\" run \"$1\" --out \"$2\" --force -q"
            ))
            .arg(&bin)
            .arg(&config)
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success());
        for name in [
            "summary.json",
            "trajectory.csv",
            "tensions.csv",
            "trajectory.npz",
        ] {
            let m = fs::metadata(out.join(name)).unwrap().permissions().mode() & 0o777;
            assert_eq!(m, mode, "{name} under umask {umask}: {m:o}");
        }
    }
}

#[test]
fn stale_temporaries_of_a_killed_process_are_removed_and_live_ones_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "c.toml", SHORT);
    let out = tmp.path().join("out");
    fs::create_dir(&out).unwrap();
    // No process has id 4194305 (above Linux's largest), so this one's writer is dead.
    let stale = out.join(".larvamech-tmp-4194305-summary.json.Ab12Cd.tmp");
    fs::write(&stale, "half").unwrap();
    let live = out.join(format!(
        ".larvamech-tmp-{}-summary.json.Ef34Gh.tmp",
        std::process::id()
    ));
    fs::write(&live, "being written").unwrap();
    larvamech()
        .args(["run", "-q", "--force"])
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    assert!(!stale.exists(), "a dead process's temporary was left");
    assert!(live.exists(), "a live process's temporary was removed");

    // A directory holding only stale temporaries counts as empty: no --force needed.
    let out2 = tmp.path().join("out2");
    fs::create_dir(&out2).unwrap();
    fs::write(out2.join(".larvamech-tmp-4194305-runs.csv.x.tmp"), "").unwrap();
    larvamech()
        .args(["run", "-q"])
        .arg(&config)
        .arg("--out")
        .arg(&out2)
        .assert()
        .success();
}

#[test]
fn a_forced_run_that_fails_part_way_leaves_no_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "c.toml", SHORT);
    let out = tmp.path().join("out");
    larvamech()
        .args(["run", "-q"])
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    // The second run's tensions.csv cannot be moved into place: the directory then holds
    // new and old files, and no summary.json claims them as one run.
    let a = larvamech()
        .args(["run", "-q", "--force"])
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .env("LARVAMECH_TEST_FAULT", "rename:tensions.csv")
        .assert()
        .code(2);
    assert!(stderr_of(&a).contains("tensions.csv"));
    assert!(!out.join("summary.json").exists());
    assert!(temporaries(&out).is_empty());
}

#[test]
fn a_multi_megabyte_line_gives_a_short_message() {
    let tmp = tempfile::tempdir().unwrap();
    let long: String = (0..400_000).map(|_| "0.0, ").collect();
    let text = format!("[initial]\nx = [{long}\"bad\"]\n");
    let config = write(tmp.path(), "c.toml", &text);
    let a = larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(tmp.path().join("out"))
        .assert()
        .code(2);
    let stderr = stderr_of(&a);
    assert!(stderr.len() < 4000, "{} bytes of message", stderr.len());
    assert!(stderr.contains("c.toml:2:"), "{stderr}");
    assert!(
        stderr.contains("\"bad\""),
        "the excerpt shows the bad value: {stderr}"
    );

    // The same for a value the library refuses (a span from the resolved config).
    let text = format!("[initial]\nx = [{long}0.0]\n");
    let config = write(tmp.path(), "c.toml", &text);
    let a = larvamech()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(tmp.path().join("out"))
        .assert()
        .code(2);
    assert!(stderr_of(&a).len() < 4000, "{} bytes", stderr_of(&a).len());
}

#[test]
fn an_overflowing_grid_is_reported_with_its_size() {
    let tmp = tempfile::tempdir().unwrap();
    let axes: String = (0..5)
        .map(|i| format!("\"initial.x[{i}]\" = {{ start = 0.0, stop = 1.0, num = 10000000 }}\n"))
        .collect();
    let sweep = write(tmp.path(), "s.toml", &format!("{SHORT}\n[sweep]\n{axes}"));
    let a = larvamech()
        .arg("sweep")
        .arg(&sweep)
        .arg("--out")
        .arg(tmp.path().join("out"))
        .assert()
        .code(2);
    let stderr = stderr_of(&a);
    assert!(
        stderr.contains("has 100000000000000000000000000000000000 runs"),
        "{stderr}"
    );
    assert!(!stderr.contains("18446744073709551615"), "{stderr}");
}

mod resume {
    use super::*;

    fn sweep_file(dir: &Path, base_extra: &str) -> PathBuf {
        write(
            dir,
            "s.toml",
            &format!(
                "{SHORT}{base_extra}\n[sweep]\n\"damping.zeta\" = [0.0, 0.1, 0.2, 0.3, 0.4]\n"
            ),
        )
    }

    fn sweep(file: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
        larvamech()
            .args(["sweep", "-q"])
            .arg(file)
            .arg("--out")
            .arg(out)
            .args(extra)
            .env("RAYON_NUM_THREADS", "1")
            .assert()
    }

    #[test]
    fn a_resume_with_another_base_config_is_refused_naming_the_key() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("out");
        sweep(&sweep_file(tmp.path(), ""), &out, &["--limit", "2"]).success();
        let other = sweep_file(tmp.path(), "scheme = \"euler\"\n");
        let a = sweep(&other, &out, &["--resume"]).code(2);
        let stderr = stderr_of(&a);
        assert!(
            stderr.contains("the base config differs: run.scheme"),
            "{stderr}"
        );
        assert!(
            stderr.contains("symplectic") && stderr.contains("euler"),
            "{stderr}"
        );
        // The table was not touched.
        assert_eq!(
            fs::read_to_string(out.join("runs.csv"))
                .unwrap()
                .lines()
                .count(),
            3
        );
    }

    #[test]
    fn edited_or_damaged_rows_are_refused_naming_row_and_column() {
        let tmp = tempfile::tempdir().unwrap();
        let file = sweep_file(tmp.path(), "");
        let out = tmp.path().join("out");
        sweep(&file, &out, &["--limit", "2"]).success();
        let good = fs::read_to_string(out.join("runs.csv")).unwrap();
        let mut lines: Vec<String> = good.lines().map(String::from).collect();
        let header: Vec<&str> = lines[0].split(',').collect();
        let kinetic = header.iter().position(|c| *c == "kinetic").unwrap();

        let edit = |row: usize, col: usize, value: &str| {
            let mut cells: Vec<String> = lines[row].split(',').map(String::from).collect();
            cells[col] = value.to_string();
            let mut l = lines.clone();
            l[row] = cells.join(",");
            l.join("\n") + "\n"
        };
        for (text, expect) in [
            (edit(2, kinetic, "x1.5"), "row 1, column kinetic"),
            (edit(1, kinetic, "1.50"), "row 0, column kinetic"),
            (
                edit(1, header.len() - 3, "-7"),
                "row 0, column balance_error",
            ),
            (edit(2, 2, "walking"), "row 1, column status"),
        ] {
            fs::write(out.join("runs.csv"), &text).unwrap();
            let a = sweep(&file, &out, &["--resume"]).code(2);
            assert!(
                stderr_of(&a).contains(expect),
                "{expect}: {}",
                stderr_of(&a)
            );
        }
        lines[2].push_str(",1");
        fs::write(out.join("runs.csv"), lines.join("\n") + "\n").unwrap();
        let a = sweep(&file, &out, &["--resume"]).code(2);
        assert!(stderr_of(&a).contains("row 1 has"), "{}", stderr_of(&a));

        // The record itself, edited, or gone.
        fs::write(out.join("runs.csv"), &good).unwrap();
        let record = fs::read_to_string(out.join("runs.sweep.json")).unwrap();
        fs::write(out.join("runs.sweep.json"), record.replace("0.4", "0.5")).unwrap();
        let a = sweep(&file, &out, &["--resume"]).code(2);
        assert!(
            stderr_of(&a).contains("edited or damaged"),
            "{}",
            stderr_of(&a)
        );
        fs::remove_file(out.join("runs.sweep.json")).unwrap();
        let a = sweep(&file, &out, &["--resume"]).code(2);
        assert!(
            stderr_of(&a).contains("runs.sweep.json is not"),
            "{}",
            stderr_of(&a)
        );

        // Untouched, it resumes to the table of an uninterrupted sweep, byte for byte.
        fs::write(out.join("runs.sweep.json"), &record).unwrap();
        sweep(&file, &out, &["--resume"]).success();
        let whole = tmp.path().join("whole");
        sweep(&file, &whole, &[]).success();
        assert_eq!(
            fs::read(out.join("runs.csv")).unwrap(),
            fs::read(whole.join("runs.csv")).unwrap()
        );
        assert_eq!(
            fs::read(out.join("runs.parquet")).unwrap(),
            fs::read(whole.join("runs.parquet")).unwrap()
        );
    }
}

mod signals {
    use super::*;
    use std::time::{Duration, Instant};

    /// Sends `signal` to the process `pid`.
    fn kill(signal: &str, pid: u32) {
        let ok = std::process::Command::new("kill")
            .args([signal, &pid.to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill {signal} {pid}");
    }

    /// Starts `args`, waits until `ready` holds, sends `signal`, and returns the exit code and
    /// how long the process took to stop after the signal.
    fn interrupt(
        args: &[&std::ffi::OsStr],
        signal: &str,
        ready: impl Fn() -> bool,
    ) -> (Option<i32>, Duration, String) {
        let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("larvamech"))
            .args(args)
            .env("RAYON_NUM_THREADS", "1")
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while !ready() {
            assert!(
                child.try_wait().unwrap().is_none(),
                "ended before the signal"
            );
            assert!(
                start.elapsed() < Duration::from_secs(120),
                "never got ready"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        kill(signal, child.id());
        let sent = Instant::now();
        let out = child.wait_with_output().unwrap();
        (
            out.status.code(),
            sent.elapsed(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    }

    /// A sweep of several chunks (64 runs each on one thread) of runs long enough that the
    /// signal lands while one is running.
    fn long_sweep(dir: &Path) -> PathBuf {
        write(
            dir,
            "long.toml",
            "[friction]\ngamma = 0.0\n[initial]\nx = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]\n[run]\ndt = 1e-3\nt_end = 600.0\n[sweep]\n\"damping.zeta\" = { start = 0.0, stop = 0.5, num = 192 }\n",
        )
    }

    #[test]
    fn an_interrupted_sweep_keeps_a_valid_table_that_resumes_exactly() {
        let tmp = tempfile::tempdir().unwrap();
        let file = long_sweep(tmp.path());
        for signal in ["-INT", "-TERM"] {
            let out = tmp.path().join(format!("out{signal}"));
            let csv = out.join("runs.csv");
            let (code, _took, stderr) = interrupt(
                &[
                    "sweep".as_ref(),
                    "-q".as_ref(),
                    file.as_os_str(),
                    "--out".as_ref(),
                    out.as_os_str(),
                ],
                signal,
                || csv.exists(),
            );
            assert_eq!(code, Some(130), "{signal}: {stderr}");
            assert!(stderr.contains("--resume"), "{stderr}");
            assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
            let rows = fs::read_to_string(&csv).unwrap().lines().count() - 1;
            assert!(rows > 0 && rows < 192, "{rows} rows");
            larvamech()
                .args(["sweep", "-q", "--resume"])
                .arg(&file)
                .arg("--out")
                .arg(&out)
                .env("RAYON_NUM_THREADS", "1")
                .assert()
                .success();
        }
        let whole = tmp.path().join("whole");
        larvamech()
            .args(["sweep", "-q"])
            .arg(&file)
            .arg("--out")
            .arg(&whole)
            .env("RAYON_NUM_THREADS", "2")
            .assert()
            .success();
        for signal in ["-INT", "-TERM"] {
            let out = tmp.path().join(format!("out{signal}"));
            assert_eq!(
                fs::read(out.join("runs.csv")).unwrap(),
                fs::read(whole.join("runs.csv")).unwrap(),
                "{signal}: the resumed table differs"
            );
        }
    }
}
