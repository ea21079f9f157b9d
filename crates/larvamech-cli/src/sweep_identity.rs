//! What identifies a sweep, recorded beside its table (`runs.sweep.json`) and checked by
//! `--resume`, so that a table is only ever continued by the sweep that began it.
//!
//! The record holds the program version, the resolved config of the first run (every default
//! written out, so that a changed default or an edited base key shows) and the swept axes with
//! their expanded values, plus a 64-bit FNV-1a digest of those three. Run `k` is the base with
//! the axes' `k`-th values set, so these fix every run of the sweep. The record is kept whole
//! (not only the digest) so that a refusal can name what differs.

use crate::output::OutDir;
use miette::{Result, miette};
use serde_json::{Value, json};
use std::io::Write;
use std::path::Path;

/// The file name of the record.
pub const FILE: &str = "runs.sweep.json";

/// Builds the identity of a sweep.
pub fn identity(first_run: &crate::config::Config, mode: &str, axes: Value) -> Value {
    let content = json!({
        "version": larvamech::VERSION,
        "base": first_run,
        "sweep": { "mode": mode, "axes": axes },
    });
    let digest = format!("{:016x}", fnv1a(content.to_string().as_bytes()));
    json!({
        "program": "larvamech",
        "what": "the identity of the sweep whose table is runs.csv; `larvamech sweep --resume` checks it",
        "digest": digest,
        "identity": content,
    })
}

/// Writes the record (atomically; never stopped half-way by a signal).
pub fn write(dir: &OutDir, record: &Value) -> Result<()> {
    dir.write_atomic_always(FILE, |f| {
        serde_json::to_writer_pretty(&mut *f, record).map_err(|e| miette!("{e}"))?;
        writeln!(f).map_err(|e| miette!("{e}"))
    })?;
    Ok(())
}

/// Checks the record in `dir` against this sweep's; `Ok(false)` if there is none.
pub fn verify(dir: &Path, expected: &Value) -> Result<bool> {
    let path = dir.join(FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(e) => {
            return Err(miette!(
                "cannot read {}: {}",
                path.display(),
                crate::output::io_cause(&e)
            ));
        }
    };
    let refuse = |what: String| {
        miette!(
            help = "resume with the sweep file (and program) that began the table, or start it again with --force and without --resume",
            "cannot resume into {}: {what}",
            dir.display()
        )
    };
    let found: Value = serde_json::from_str(&text)
        .map_err(|e| refuse(format!("{} is not valid JSON ({e})", path.display())))?;
    let content = &found["identity"];
    let digest = format!("{:016x}", fnv1a(content.to_string().as_bytes()));
    if found["digest"].as_str() != Some(digest.as_str()) {
        return Err(refuse(format!(
            "{} has been edited or damaged (its digest does not match its content)",
            path.display()
        )));
    }
    let want = &expected["identity"];
    if content["version"] != want["version"] {
        return Err(refuse(format!(
            "the table was made by larvamech {}, this is larvamech {}; results could differ",
            short(&content["version"]),
            larvamech::VERSION
        )));
    }
    if let Some((at, old, new)) = first_difference(&content["sweep"], &want["sweep"], "") {
        return Err(refuse(format!(
            "the [sweep] table differs: {} was {} when the table was begun, and is now {}",
            if at.is_empty() { "it" } else { at.as_str() },
            short(&old),
            short(&new)
        )));
    }
    if let Some((at, old, new)) = first_difference(&content["base"], &want["base"], "") {
        return Err(refuse(format!(
            "the base config differs: {at} was {} when the table was begun, and is now {}",
            short(&old),
            short(&new)
        )));
    }
    Ok(true)
}

/// The first place where `a` and `b` differ, as (dotted path, value in `a`, value in `b`).
fn first_difference(a: &Value, b: &Value, at: &str) -> Option<(String, Value, Value)> {
    let join = |key: &str| {
        if at.is_empty() {
            key.to_string()
        } else {
            format!("{at}.{key}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (key, va) in x {
                let vb = y.get(key).unwrap_or(&Value::Null);
                if let Some(d) = first_difference(va, vb, &join(key)) {
                    return Some(d);
                }
            }
            y.iter()
                .find(|(key, _)| !x.contains_key(*key))
                .map(|(key, vb)| (join(key), Value::Null, vb.clone()))
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (va, vb))| first_difference(va, vb, &format!("{at}[{i}]"))),
        _ if a == b => None,
        _ => Some((at.to_string(), a.clone(), b.clone())),
    }
}

/// A value as text, cut short if long (a config can hold long lists).
fn short(v: &Value) -> String {
    let text = match v {
        Value::Null => "absent".to_string(),
        other => other.to_string(),
    };
    crate::excerpt::shorten(&text, 80)
}

/// FNV-1a, 64 bits: a small, fixed, well-known digest (not for security: it tells an edited
/// or different sweep from this one, and the record itself says what differs).
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}
