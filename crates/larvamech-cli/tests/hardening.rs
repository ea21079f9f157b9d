//! Faults a user meets: a full disk, an unwritable directory, files of a killed process, a
//! resumed table that is not this sweep's, a huge line in a config, result file modes.

mod common;

use common::{larvamech, stderr_of, temporaries, write};
use std::fs;
use std::path::{Path, PathBuf};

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
    let bin = common::bin();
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
    use std::io::Read;
    use std::time::{Duration, Instant};

    /// The most a command may take to stop after the signal (#11: "about a second"). The runs
    /// poll it every few thousand steps (well under a millisecond); the rest is process exit
    /// and writing what is kept, on a shared machine.
    const PROMPT: Duration = Duration::from_secs(1);
    /// A command still running this long after the signal is killed, and the test fails.
    const HUNG: Duration = Duration::from_secs(15);

    /// Sends `signal` to the process `pid`.
    fn kill(signal: &str, pid: u32) {
        let ok = std::process::Command::new("kill")
            .args([signal, &pid.to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill {signal} {pid}");
    }

    /// Starts `args`, waits until `ready` holds (given the time since the start), sends
    /// `signal`, and returns the exit code, how long the process took to stop after the signal,
    /// and its stderr. A process that has not stopped [`HUNG`] after the signal is killed and
    /// the test fails.
    fn interrupt(
        args: &[&std::ffi::OsStr],
        signal: &str,
        ready: impl Fn(Duration) -> bool,
    ) -> (Option<i32>, Duration, String) {
        let mut child = std::process::Command::new(common::bin())
            .args(args)
            .env("RAYON_NUM_THREADS", "1")
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut pipe = child.stderr.take().unwrap();
        // Read on a thread, so that the child can never block on a full pipe.
        let reader = std::thread::spawn(move || {
            let mut text = String::new();
            let _ = pipe.read_to_string(&mut text);
            text
        });
        let start = Instant::now();
        while !ready(start.elapsed()) {
            assert!(
                child.try_wait().unwrap().is_none(),
                "ended before the signal: {}",
                reader.join().unwrap()
            );
            assert!(
                start.elapsed() < Duration::from_secs(120),
                "never got ready"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        kill(signal, child.id());
        let sent = Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if sent.elapsed() > HUNG {
                let _ = child.kill();
                let _ = child.wait();
                panic!("{signal}: still running {HUNG:?} after the signal (killed)");
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        (status.code(), sent.elapsed(), reader.join().unwrap())
    }

    /// The files of `dir` (not recursive), by name, with their bytes.
    fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut f: Vec<(String, Vec<u8>)> = fs::read_dir(dir)
            .unwrap()
            .flatten()
            .filter(|e| e.path().is_file())
            .map(|e| {
                (
                    e.file_name().to_string_lossy().into_owned(),
                    fs::read(e.path()).unwrap(),
                )
            })
            .collect();
        f.sort();
        f
    }

    fn assert_stopped_promptly(signal: &str, code: Option<i32>, took: Duration, stderr: &str) {
        assert_eq!(code, Some(130), "{signal}: {stderr}");
        assert!(
            took < PROMPT,
            "{signal}: took {took:?} to stop (at most {PROMPT:?}): {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{signal}: {stderr}");
        eprintln!("{signal}: stopped {took:?} after the signal");
    }

    #[test]
    fn a_long_run_stops_at_once_and_leaves_the_previous_results_as_they_were() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("out");
        larvamech()
            .args(["run", "-q"])
            .arg(write(tmp.path(), "short.toml", SHORT))
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
        let before = files(&out);
        // About 10⁹ steps: minutes, unless the run itself looks at the signal.
        let long = write(
            tmp.path(),
            "long.toml",
            "[friction]\ngamma = 0.0\n[initial]\nx = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]\n[run]\ndt = 1e-4\nt_end = 100000.0\nrecord_every = 1000000\n",
        );
        for signal in ["-INT", "-TERM"] {
            let (code, took, stderr) = interrupt(
                &[
                    "run".as_ref(),
                    long.as_os_str(),
                    "--force".as_ref(),
                    "--out".as_ref(),
                    out.as_os_str(),
                ],
                signal,
                // Past reading the config: inside the run.
                |since| since > Duration::from_millis(500),
            );
            assert_stopped_promptly(signal, code, took, &stderr);
            assert!(stderr.contains("interrupted"), "{signal}: {stderr}");
            assert!(
                temporaries(&out).is_empty(),
                "{signal}: {:?}",
                temporaries(&out)
            );
            // Nothing of the stopped run was written: the previous run's files are intact.
            assert!(files(&out) == before, "{signal}: the directory changed");
        }
    }

    /// A sweep of one chunk whose fifth run is long (10⁸ steps: seconds even on the compact
    /// path, where 1.6·10⁷ steps once took 2 s and now take less than the test's 300 ms wait)
    /// and the others instant: a signal once it has started lands inside that run, with the
    /// first four finished.
    fn one_chunk_sweep(dir: &Path) -> PathBuf {
        write(
            dir,
            "chunk.toml",
            "[friction]\ngamma = 0.0\n[initial]\nx = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]\n[run]\ndt = 1e-3\nrecord_every = 10000\n[sweep]\nmode = \"zip\"\n\"run.t_end\" = [10.0, 10.0, 10.0, 10.0, 100000.0, 10.0, 10.0, 10.0]\n",
        )
    }

    fn sweep_args<'a>(
        file: &'a Path,
        out: &'a Path,
        extra: &[&'a str],
    ) -> Vec<&'a std::ffi::OsStr> {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "sweep".as_ref(),
            "-q".as_ref(),
            file.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ];
        args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
        args
    }

    fn resume(file: &Path, out: &Path, extra: &[&str]) {
        larvamech()
            .args(["sweep", "-q", "--resume"])
            .arg(file)
            .arg("--out")
            .arg(out)
            .args(extra)
            .env("RAYON_NUM_THREADS", "1")
            .assert()
            .success();
    }

    #[test]
    fn a_sweep_stops_inside_a_chunk_keeping_the_runs_finished_before_and_resumes_exactly() {
        let tmp = tempfile::tempdir().unwrap();
        let file = one_chunk_sweep(tmp.path());
        let keep = ["--keep-trajectories"];
        let whole = tmp.path().join("whole");
        larvamech()
            .args(sweep_args(&file, &whole, &keep))
            .env("RAYON_NUM_THREADS", "1")
            .assert()
            .success();
        let whole_csv = fs::read_to_string(whole.join("runs.csv")).unwrap();
        // The table is the same with and without trajectories; with them, each run is a group
        // of its own, without them the chunk is one group.
        for (signal, extra) in [("-INT", &[][..]), ("-TERM", &keep[..])] {
            let out = tmp.path().join(format!("out{signal}"));
            let record = out.join("runs.sweep.json");
            let (code, took, stderr) =
                interrupt(&sweep_args(&file, &out, extra), signal, |since| {
                    record.exists() && since > Duration::from_millis(300)
                });
            assert_stopped_promptly(signal, code, took, &stderr);
            assert!(
                stderr.contains("holds the 4 finished runs of 8") && stderr.contains("--resume"),
                "{signal}: {stderr}"
            );
            assert!(
                temporaries(&out).is_empty(),
                "{signal}: {:?}",
                temporaries(&out)
            );
            // A valid partial table: the first four rows of the whole sweep's, as they are there.
            let partial = fs::read_to_string(out.join("runs.csv")).unwrap();
            let prefix: String = whole_csv
                .lines()
                .take(5)
                .map(|l| format!("{l}\n"))
                .collect();
            assert_eq!(partial, prefix, "{signal}");
            assert!(out.join("runs.parquet").exists(), "{signal}");
            if !extra.is_empty() {
                // The stopped run's trajectory, cut short, was not written.
                let kept: Vec<String> = files(&out.join("trajectories"))
                    .into_iter()
                    .map(|(name, _)| name)
                    .collect();
                assert_eq!(
                    kept,
                    (0..4)
                        .map(|k| format!("run_{k:06}.npz"))
                        .collect::<Vec<_>>(),
                    "{signal}"
                );
            }
            resume(&file, &out, extra);
            for name in ["runs.csv", "runs.parquet"] {
                assert!(
                    fs::read(out.join(name)).unwrap() == fs::read(whole.join(name)).unwrap(),
                    "{signal}: the resumed {name} differs from an uninterrupted sweep's"
                );
            }
            if !extra.is_empty() {
                assert!(
                    files(&out.join("trajectories")) == files(&whole.join("trajectories")),
                    "{signal}: the resumed trajectories differ"
                );
            }
        }
    }

    #[test]
    fn a_batch_inside_a_chunk_stops_too_and_its_table_resumes_exactly() {
        let tmp = tempfile::tempdir().unwrap();
        // Eight bodies of one layout and duration: one group on the batched engine, seconds.
        let file = write(
            tmp.path(),
            "batch.toml",
            "[friction]\ngamma = 0.0\n[initial]\nx = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]\n[run]\ndt = 1e-3\nt_end = 12000.0\n[sweep]\n\"damping.zeta\" = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]\n",
        );
        let out = tmp.path().join("out");
        let record = out.join("runs.sweep.json");
        let (code, took, stderr) = interrupt(&sweep_args(&file, &out, &[]), "-INT", |since| {
            record.exists() && since > Duration::from_millis(300)
        });
        assert_stopped_promptly("-INT", code, took, &stderr);
        assert!(
            stderr.contains("holds the 0 finished runs of 8"),
            "{stderr}"
        );
        assert!(temporaries(&out).is_empty());
        let partial = fs::read_to_string(out.join("runs.csv")).unwrap();
        assert_eq!(partial.lines().count(), 1, "only the header: {partial}");
        resume(&file, &out, &[]);
        let whole = tmp.path().join("whole");
        larvamech()
            .args(sweep_args(&file, &whole, &[]))
            .env("RAYON_NUM_THREADS", "1")
            .assert()
            .success();
        assert!(
            fs::read(out.join("runs.csv")).unwrap() == fs::read(whole.join("runs.csv")).unwrap()
        );
        assert!(
            fs::read(out.join("runs.parquet")).unwrap()
                == fs::read(whole.join("runs.parquet")).unwrap()
        );
    }

    #[test]
    fn reproduce_stops_inside_a_figure_keeping_the_finished_ones_whole() {
        let tmp = tempfile::tempdir().unwrap();
        for signal in ["-INT", "-TERM"] {
            let out = tmp.path().join(format!("out{signal}"));
            let done = out.join("fig3b");
            // Fig. 3B takes milliseconds, Fig. 5A at its full size many seconds. The signal comes
            // as soon as fig3b/ appears: while it is written or early in Fig. 5A; either way the
            // figure computed is written whole and nothing after it.
            let (code, took, stderr) = interrupt(
                &[
                    "reproduce".as_ref(),
                    "-q".as_ref(),
                    "fig3b".as_ref(),
                    "fig5a".as_ref(),
                    "--out".as_ref(),
                    out.as_os_str(),
                ],
                signal,
                |_| done.exists(),
            );
            assert_stopped_promptly(signal, code, took, &stderr);
            assert!(
                temporaries(&out).is_empty(),
                "{signal}: {:?}",
                temporaries(&out)
            );
            let finished = files(&done);
            assert!(
                finished.iter().any(|(n, _)| n.ends_with(".csv"))
                    && finished.iter().all(|(_, bytes)| !bytes.is_empty()),
                "{signal}: {:?}",
                finished.iter().map(|(n, _)| n).collect::<Vec<_>>()
            );
            for absent in ["fig5a", "report.html", "report.md", "claims.json"] {
                assert!(!out.join(absent).exists(), "{signal}: {absent} was written");
            }
        }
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
            let (code, took, stderr) =
                interrupt(&sweep_args(&file, &out, &[]), signal, |_| csv.exists());
            assert_stopped_promptly(signal, code, took, &stderr);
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

/// `reproduce --set NAME=VALUE` and `--params` reach `ReproduceParams::set`: every declared
/// parameter accepts what its documented range allows and refuses the rest (out of range, NaN,
/// infinities it does not allow, text that is no number) with a message naming it, never a
/// panic, and a refused value leaves the parameter as it was.
mod reproduce_params {
    use larvamech_experiments::{Allowed, ReproduceParams};
    use proptest::prelude::*;

    /// Texts `allowed` admits (`f` in [0, 1) picks one inside the range).
    fn inside(allowed: Allowed, f: f64) -> Vec<String> {
        match allowed {
            Allowed::Number {
                lo,
                lo_included,
                hi,
                hi_included,
            } => {
                let span = if hi.is_finite() { hi - lo } else { 1e9 };
                // Strictly inside: neither end, whichever is excluded.
                let v = lo + (0.001 + 0.998 * f) * span;
                let mut texts = vec![format!("{v}"), format!("{v:e}"), format!(" {v} ")];
                if lo_included {
                    texts.push(format!("{lo}"));
                }
                if hi_included {
                    texts.push(if hi.is_finite() {
                        format!("{hi}")
                    } else {
                        "inf".into()
                    });
                }
                texts
            }
            Allowed::Count { lo, hi } => {
                let k = lo + ((hi - lo) as f64 * f) as usize;
                vec![lo.to_string(), k.to_string(), hi.to_string()]
            }
            Allowed::Scheme => ["euler", "symplectic", "exact"].map(String::from).to_vec(),
            Allowed::Choice(_) => choices(allowed),
            Allowed::Each { lo, hi, infinite } => {
                let span = if hi.is_finite() { hi - lo } else { 1e9 };
                let a = lo + (0.001 + 0.998 * f) * span;
                let b = lo + (0.999 - 0.998 * f) * span;
                let mut texts = vec![format!("{a}"), format!("{a}, {b}"), format!(" {b},{a} ")];
                if hi.is_finite() {
                    texts.push(format!("{hi}"));
                }
                if infinite {
                    texts.push(format!("{lo}, inf"));
                }
                texts
            }
        }
    }

    /// The names a choice's description lists ("one of a, b, c" or "a or b"): every one of them
    /// must be accepted, so that the refusal message lists only values that work.
    fn choices(allowed: Allowed) -> Vec<String> {
        let Allowed::Choice(what) = allowed else {
            return Vec::new();
        };
        what.trim_start_matches("one of ")
            .split(", ")
            .flat_map(|part| part.split(" or "))
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect()
    }

    /// A list parameter's values as numbers.
    fn list(text: &str) -> Vec<f64> {
        text.split(',')
            .map(|v| v.trim().parse::<f64>().unwrap())
            .collect()
    }

    /// Texts `allowed` refuses; `f` in [0, 1) picks how far outside, `garbage` is no number.
    fn outside(allowed: Allowed, f: f64, garbage: &str) -> Vec<String> {
        let mut texts = vec![
            garbage.to_string(),
            String::new(),
            "1,5".into(),
            "0x10".into(),
        ];
        match allowed {
            Allowed::Number {
                lo,
                lo_included,
                hi,
                hi_included,
            } => {
                texts.extend(["NaN", "nan", "-inf"].map(String::from));
                let beyond = |end: f64| (1.0 + f) * end.abs().max(1.0);
                texts.push(format!("{}", lo - beyond(lo)));
                if !lo_included {
                    texts.push(format!("{lo}"));
                }
                if hi.is_finite() {
                    texts.push(format!("{}", hi + beyond(hi)));
                    texts.push(format!("{:e}", hi * 1e300));
                    texts.push("inf".into());
                    if !hi_included {
                        texts.push(format!("{hi}"));
                    }
                } else if !hi_included {
                    texts.push("inf".into());
                }
            }
            Allowed::Count { lo, hi } => {
                texts.extend(["-1", "2.5", "1e3", "NaN", "inf"].map(String::from));
                texts.push((hi + 1 + (f * 1e6) as usize).to_string());
                texts.push("99999999999999999999999".into());
                if lo > 0 {
                    texts.push((lo - 1).to_string());
                }
            }
            Allowed::Scheme => {
                texts.extend(["1", "Euler", "rk4", "exact "].map(String::from));
            }
            Allowed::Choice(_) => {
                texts.extend(["1", "inf", "Rigid", "ring,open", "tuned literal"].map(String::from));
            }
            Allowed::Each { lo, hi, infinite } => {
                // "1,5" is a list, and may well be a valid one.
                texts.retain(|t| t != "1,5");
                texts.extend(["NaN", "-inf", "1,,2", "1;2", "[1, 2]"].map(String::from));
                let beyond = |end: f64| (1.0 + f) * end.abs().max(1.0);
                texts.push(format!("{}", lo - beyond(lo)));
                if !infinite {
                    texts.push(format!("{lo}"));
                    texts.push("inf".into());
                }
                if hi.is_finite() {
                    texts.push(format!("{}, {}", lo + 0.5 * (hi - lo), hi + beyond(hi)));
                }
            }
        }
        // " exact " trims to a scheme name: not refused; nor is garbage that happens to be a
        // choice's name.
        let valid = choices(allowed);
        texts.retain(|t| !(allowed == Allowed::Scheme && t == "exact "));
        texts.retain(|t| !valid.iter().any(|v| v == t.trim()));
        texts
    }

    /// The value `name` holds, as `entries` shows it.
    fn shown(p: &ReproduceParams, name: &str) -> String {
        p.entries()
            .into_iter()
            .find(|(n, _, _)| *n == name)
            .map(|(_, v, _)| v)
            .expect("a declared parameter")
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 64,
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        #[test]
        fn every_parameter_takes_its_range_and_refuses_the_rest(
            f in 0.0f64..1.0,
            garbage in "[a-zA-Z#;=\\[\\] ]{1,16}".prop_filter(
                "not a number nor a scheme",
                |g| g.trim().parse::<f64>().is_err()
                    && !["euler", "symplectic", "exact"].contains(&g.trim()),
            ),
        ) {
            for &name in ReproduceParams::names() {
                let allowed = ReproduceParams::allowed(name).expect("declared");
                for text in inside(allowed, f) {
                    let mut p = ReproduceParams::default();
                    prop_assert!(
                        p.set(name, &text).is_ok(),
                        "{name} = {text:?} is in {allowed} but was refused: {}",
                        p.set(name, &text).unwrap_err()
                    );
                    // The value set is the value written (numbers exactly).
                    let value = shown(&p, name);
                    match allowed {
                        Allowed::Scheme | Allowed::Choice(_) => prop_assert_eq!(value, text.trim()),
                        Allowed::Each { .. } => prop_assert_eq!(list(&value), list(&text), "{}", name),
                        _ => prop_assert_eq!(
                            value.parse::<f64>().unwrap(),
                            text.trim().parse::<f64>().unwrap(),
                            "{}", name
                        ),
                    }
                }
                for text in outside(allowed, f, &garbage) {
                    let mut p = ReproduceParams::default();
                    let message = match p.set(name, &text) {
                        Ok(()) => {
                            return Err(TestCaseError::fail(format!(
                                "{name} = {text:?} is outside {allowed} but was accepted"
                            )));
                        }
                        Err(e) => e.to_string(),
                    };
                    prop_assert!(
                        message.starts_with(&format!("{name} = ")),
                        "the message does not name {}: {}", name, message
                    );
                    prop_assert!(
                        message.contains(&format!("must be {allowed}")),
                        "the message does not say what is allowed: {}", message
                    );
                    prop_assert_eq!(&p, &ReproduceParams::default(), "a refused value changed {}", name);
                }
            }
        }
    }

    #[test]
    fn an_unknown_name_is_refused_listing_the_known_ones() {
        let mut p = ReproduceParams::default();
        let message = p.set("fig5_point", "3").unwrap_err().to_string();
        assert!(message.contains("fig5_point"), "{message}");
        assert!(message.contains("unknown parameter"), "{message}");
        assert!(message.contains("fig5_points"), "{message}");
    }
}

/// A command's stdout whose reader has already gone, as `larvamech modes | head -1` leaves it
/// once `head` exits: every write fails with a broken pipe (the read end is closed before the
/// command starts, so no write can slip into the pipe's buffer first).
fn closed_pipe() -> std::io::PipeWriter {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    writer
}

#[test]
fn a_reader_that_leaves_early_ends_the_output_not_the_command() {
    // `modes` prints its result; `run` prints a report after its files are written.
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "c.toml", SHORT);
    let out = tmp.path().join("out");
    let modes = std::process::Command::new(common::bin())
        .arg("modes")
        .stdout(closed_pipe())
        .output()
        .unwrap();
    let run = std::process::Command::new(common::bin())
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .stdout(closed_pipe())
        .output()
        .unwrap();
    for (what, o) in [("modes", &modes), ("run", &run)] {
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!stderr.contains("panicked"), "{what}: {stderr}");
        assert_eq!(o.status.code(), Some(0), "{what}: {stderr}");
    }
    // The run's results are whole.
    let summary = fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(serde_json::from_str::<serde_json::Value>(&summary).is_ok());
}

#[test]
fn a_full_standard_output_is_an_error_that_says_so() {
    let full = match fs::OpenOptions::new().write(true).open("/dev/full") {
        Ok(f) => f,
        Err(_) => return, // Not Linux.
    };
    let o = std::process::Command::new(common::bin())
        .arg("modes")
        .stdout(full)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("cannot write to standard output") && !stderr.contains("panicked"),
        "{stderr}"
    );
}
