//! Result files: an output directory that refuses to be overwritten by accident, and files that
//! appear whole or not at all (each is written to a temporary name beside its final one, then
//! renamed into place).

use miette::{IntoDiagnostic, Result, WrapErr, miette};
use std::io::Write;
use std::path::{Path, PathBuf};

/// An output directory that `larvamech` may write into.
pub struct OutDir {
    path: PathBuf,
}

impl OutDir {
    /// Opens `path` for writing, creating it if needed. An existing, non-empty directory is
    /// refused unless `force` is set.
    pub fn prepare(path: &Path, force: bool) -> Result<OutDir> {
        if path.exists() {
            if !path.is_dir() {
                return Err(miette!(
                    "--out {} exists and is not a directory",
                    path.display()
                ));
            }
            let non_empty = std::fs::read_dir(path)
                .into_diagnostic()
                .wrap_err_with(|| format!("cannot read the output directory {}", path.display()))?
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
            std::fs::create_dir_all(path)
                .into_diagnostic()
                .wrap_err_with(|| {
                    format!("cannot create the output directory {}", path.display())
                })?;
        }
        Ok(OutDir {
            path: path.to_path_buf(),
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the file `name` atomically: `fill` writes into a temporary file in the same
    /// directory, which is renamed to `name` only once `fill` has succeeded.
    pub fn write_atomic(
        &self,
        name: &str,
        fill: impl FnOnce(&mut std::fs::File) -> Result<()>,
    ) -> Result<PathBuf> {
        let target = self.path.join(name);
        let mut tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(".tmp")
            .tempfile_in(&self.path)
            .into_diagnostic()
            .wrap_err_with(|| {
                format!("cannot create a temporary file in {}", self.path.display())
            })?;
        fill(tmp.as_file_mut()).wrap_err_with(|| format!("while writing {}", target.display()))?;
        tmp.as_file_mut().flush().into_diagnostic()?;
        tmp.persist(&target)
            .map_err(|e| e.error)
            .into_diagnostic()
            .wrap_err_with(|| {
                format!(
                    "cannot move the finished file into place at {}",
                    target.display()
                )
            })?;
        Ok(target)
    }
}

impl OutDir {
    /// Writes `name` as CSV (atomically): `header`, then one record per row.
    pub fn write_csv<R, F>(&self, name: &str, header: &[String], rows: R) -> Result<PathBuf>
    where
        R: IntoIterator,
        R::Item: IntoIterator<Item = F>,
        F: AsRef<[u8]>,
    {
        self.write_atomic(name, |f| {
            let mut w = csv::Writer::from_writer(std::io::BufWriter::new(f));
            w.write_record(header).into_diagnostic()?;
            for row in rows {
                w.write_record(row).into_diagnostic()?;
            }
            w.flush().into_diagnostic()
        })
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
