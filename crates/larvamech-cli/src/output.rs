//! Result files: an output directory that refuses to be overwritten by accident, and files that
//! appear whole or not at all (each is written to a temporary name beside its final one, then
//! renamed into place).
//!
//! Temporaries are named `.larvamech-tmp-<pid>-<name>.<random>`: recognisably ours, and with the
//! id of the process writing them, so that one left by a killed process (SIGKILL, power loss)
//! is removed by the next command preparing that directory, while one of a live process is not.
//! Finished files get the mode any Unix tool would give them (0666 less the umask, e.g. 0644),
//! not the 0600 of a bare temporary file.
//!
//! Write errors are reported once, naming the file and the cause ("no space left on device"):
//! the writer handed to a file's producer ([`Sink`]) keeps the first error and swallows later
//! writes, so a library that writes again while unwinding (a zip archive finishing itself when
//! dropped) neither prints its own message nor masks the real one.

use crate::signal;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The start of every temporary file name.
const TMP_PREFIX: &str = ".larvamech-tmp-";

/// The temporary-name prefix of this process: `.larvamech-tmp-<pid>-`.
pub fn temp_prefix() -> String {
    format!("{TMP_PREFIX}{}-", std::process::id())
}

/// An output directory that `larvamech` may write into.
pub struct OutDir {
    path: PathBuf,
}

impl OutDir {
    /// Opens `path` for writing, creating it if needed. Stale temporaries of dead `larvamech`
    /// processes are removed first; then an existing, non-empty directory is refused unless
    /// `force` is set.
    pub fn prepare(path: &Path, force: bool) -> Result<OutDir> {
        if path.exists() {
            if !path.is_dir() {
                return Err(miette!(
                    "--out {} exists and is not a directory",
                    path.display()
                ));
            }
            remove_stale_temporaries(path);
            let non_empty = std::fs::read_dir(path)
                .map_err(|e| {
                    miette!(
                        "cannot read the output directory {}: {}",
                        path.display(),
                        io_cause(&e)
                    )
                })?
                .next()
                .is_some();
            if non_empty && !force {
                return Err(miette!(
                    help = "pass --force to write into it anyway (files of the same name are replaced), or choose another --out",
                    "the output directory {} exists and is not empty; refusing to overwrite results",
                    path.display()
                ));
            }
        } else {
            std::fs::create_dir_all(path).map_err(|e| {
                miette!(
                    "cannot create the output directory {}: {}",
                    path.display(),
                    io_cause(&e)
                )
            })?;
        }
        Ok(OutDir {
            path: path.to_path_buf(),
        })
    }

    /// A directory already prepared (a subdirectory made by [`OutDir::prepare`] earlier).
    pub fn at(path: &Path) -> OutDir {
        OutDir {
            path: path.to_path_buf(),
        }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Removes `name` if it exists (a previous run's file that would no longer describe the
    /// directory's contents).
    pub fn remove(&self, name: &str) -> Result<()> {
        let path = self.path.join(name);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => Err(miette!(
                "cannot remove the old {}: {}",
                path.display(),
                io_cause(&e)
            )),
            _ => Ok(()),
        }
    }

    /// Writes the file `name` atomically: `fill` writes into a temporary file in the same
    /// directory, which is renamed to `name` only once `fill` has succeeded. A signal stops the
    /// writing ([`signal::Interrupted`]) and leaves the old file, if any, in place.
    pub fn write_atomic(
        &self,
        name: &str,
        fill: impl FnOnce(&mut Sink) -> Result<()>,
    ) -> Result<PathBuf> {
        self.write_file(name, true, fill)
    }

    /// Like [`OutDir::write_atomic`], but not stopped by a signal: for the last, short write of
    /// what is complete (a sweep's table of finished runs).
    pub fn write_atomic_always(
        &self,
        name: &str,
        fill: impl FnOnce(&mut Sink) -> Result<()>,
    ) -> Result<PathBuf> {
        self.write_file(name, false, fill)
    }

    fn write_file(
        &self,
        name: &str,
        cancellable: bool,
        fill: impl FnOnce(&mut Sink) -> Result<()>,
    ) -> Result<PathBuf> {
        let target = self.path.join(name);
        let prefix = format!("{}{name}.", temp_prefix());
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // The kernel applies the umask to this mode, as for any file a tool creates.
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let tmp = builder
            .tempfile_in(&self.path)
            .map_err(|e| miette!("cannot write {}: {}", target.display(), io_cause(&e)))?;
        let (file, tmp_path) = tmp.into_parts();
        let mut sink = Sink {
            file,
            failed: None,
            interrupted: false,
            cancellable,
            fault: fault_for(name),
        };
        let filled = fill(&mut sink);
        if sink.interrupted {
            return Err(signal::Interrupted {
                kept: String::new(),
            }
            .into());
        }
        if let Some(e) = sink.failed.take() {
            return Err(miette!(
                "cannot write {}: {}",
                target.display(),
                io_cause(&e)
            ));
        }
        filled.wrap_err_with(|| format!("while writing {}", target.display()))?;
        sink.file.flush().into_diagnostic()?;
        drop(sink);
        if fault() == Some(Fault::Rename(name.to_string())) {
            return Err(miette!(
                "cannot move the finished file into place at {}: injected fault",
                target.display()
            ));
        }
        tmp_path.persist(&target).map_err(|e| {
            miette!(
                "cannot move the finished file into place at {}: {}",
                target.display(),
                io_cause(&e.error)
            )
        })?;
        Ok(target)
    }

    /// Writes `name` as CSV (atomically): `header`, then one record per row.
    pub fn write_csv<R, F>(&self, name: &str, header: &[String], rows: R) -> Result<PathBuf>
    where
        R: IntoIterator,
        R::Item: IntoIterator<Item = F>,
        F: AsRef<[u8]>,
    {
        self.write_atomic(name, |f| fill_csv(f, header, rows))
    }

    /// [`OutDir::write_csv`], not stopped by a signal.
    pub fn write_csv_always<R, F>(&self, name: &str, header: &[String], rows: R) -> Result<PathBuf>
    where
        R: IntoIterator,
        R::Item: IntoIterator<Item = F>,
        F: AsRef<[u8]>,
    {
        self.write_atomic_always(name, |f| fill_csv(f, header, rows))
    }
}

fn fill_csv<R, F>(f: &mut Sink, header: &[String], rows: R) -> Result<()>
where
    R: IntoIterator,
    R::Item: IntoIterator<Item = F>,
    F: AsRef<[u8]>,
{
    let mut w = csv::Writer::from_writer(io::BufWriter::new(f));
    w.write_record(header).into_diagnostic()?;
    for row in rows {
        w.write_record(row).into_diagnostic()?;
    }
    w.flush().into_diagnostic()
}

/// The writer a result file is produced into: the temporary file, keeping the first error.
pub struct Sink {
    file: std::fs::File,
    failed: Option<io::Error>,
    interrupted: bool,
    cancellable: bool,
    fault: Option<u64>,
}

impl Sink {
    fn fail(&mut self, e: io::Error) -> io::Error {
        let copy = io::Error::new(e.kind(), e.to_string());
        self.failed.get_or_insert(e);
        copy
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.failed.is_some() || self.interrupted {
            // Already failed: the error has been returned once and will be reported; whatever
            // the producer writes while unwinding goes nowhere.
            return Ok(buf.len());
        }
        if self.cancellable && signal::interrupted() {
            self.interrupted = true;
            return Err(io::Error::other("interrupted by a signal"));
        }
        if let Some(left) = self.fault.as_mut() {
            if (buf.len() as u64) > *left {
                let e = io::Error::from(io::ErrorKind::StorageFull);
                return Err(self.fail(e));
            }
            *left -= buf.len() as u64;
        }
        match self.file.write(buf) {
            Ok(n) => Ok(n),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => Err(e),
            Err(e) => Err(self.fail(e)),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.failed.is_some() || self.interrupted {
            return Ok(());
        }
        self.file.flush().map_err(|e| self.fail(e))
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file.seek(pos).map_err(|e| self.fail(e))
    }
}

/// An I/O error as the end of a sentence ("no space left on device").
pub fn io_cause(e: &io::Error) -> String {
    use io::ErrorKind as K;
    match e.kind() {
        K::StorageFull => "no space left on device".into(),
        K::QuotaExceeded => "disk quota exceeded".into(),
        K::ReadOnlyFilesystem => "read-only file system".into(),
        K::PermissionDenied => "permission denied".into(),
        K::NotADirectory => "a part of the path is not a directory".into(),
        K::NotFound => "no such file or directory".into(),
        _ => {
            // The OS text without Rust's " (os error N)" suffix, in lower case.
            let text = e.to_string();
            let text = text.split(" (os error").next().unwrap_or(&text).to_string();
            let mut chars = text.chars();
            match chars.next() {
                Some(c) => c.to_lowercase().chain(chars).collect(),
                None => text,
            }
        }
    }
}

/// Removes the temporaries of `larvamech` processes that no longer run. Best effort: what
/// cannot be removed is left, and is ignored by every reader (it has a hidden, unused name).
fn remove_stale_temporaries(dir: &Path) {
    // Without /proc there is no safe test of liveness: leave everything.
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(TMP_PREFIX)) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if Path::new(&format!("/proc/{pid}")).exists() {
            continue;
        }
        let path = entry.path();
        let _ = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
    }
}

/// A fault injected by the tests through `LARVAMECH_TEST_FAULT` (never set by users):
/// `enospc:NAME[:BYTES]` makes writing the file NAME fail with "no space left on device" after
/// BYTES bytes (default 0), `rename:NAME` makes moving it into place fail. They stand in for
/// conditions a test cannot always create (a full disk needs a mount).
#[derive(Debug, Clone, PartialEq, Eq)]
enum Fault {
    Full(String, u64),
    Rename(String),
}

fn fault() -> Option<Fault> {
    static FAULT: OnceLock<Option<Fault>> = OnceLock::new();
    FAULT
        .get_or_init(|| {
            let spec = std::env::var("LARVAMECH_TEST_FAULT").ok()?;
            let mut parts = spec.splitn(3, ':');
            match (parts.next()?, parts.next()?, parts.next()) {
                ("enospc", name, bytes) => Some(Fault::Full(
                    name.to_string(),
                    bytes.and_then(|b| b.parse().ok()).unwrap_or(0),
                )),
                ("rename", name, None) => Some(Fault::Rename(name.to_string())),
                _ => None,
            }
        })
        .clone()
}

/// The byte budget before an injected "disk full" for the file `name`, if any.
fn fault_for(name: &str) -> Option<u64> {
    match fault() {
        Some(Fault::Full(n, bytes)) if n == name || n == "*" => Some(bytes),
        _ => None,
    }
}

/// A number as written in every CSV: the shortest text that reads back to the same `f64`, in
/// exponent form when very small or very large (Rust's plain form would spell out every zero).
pub fn number(v: f64) -> String {
    let a = v.abs();
    if v != 0.0 && v.is_finite() && !(1e-5..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}
