//! A claim's verdicts under every reading of the paper, as `claims.json` and the report show
//! them.

use larvamech_experiments::Claim;
use serde_json::{Value, json};

/// A reading's value as JSON: a number where it reads as a finite one, else its text.
fn value(v: &str) -> Value {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => json!(x),
        _ => json!(v),
    }
}

/// `[{reading: {name: value, ...}, holds, measured}, ...]`.
pub fn json(c: &Claim) -> Value {
    Value::Array(
        c.readings
            .iter()
            .map(|r| {
                let reading: serde_json::Map<String, Value> = r
                    .reading
                    .iter()
                    .map(|(n, v)| (n.clone(), value(v)))
                    .collect();
                json!({"reading": reading, "holds": r.holds, "measured": r.measured})
            })
            .collect(),
    )
}

fn describe(reading: &[(String, String)]) -> String {
    reading
        .iter()
        .map(|(n, v)| format!("{n}={v}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Where the claim holds and where it fails: the count, the share by each value of each open
/// choice, and the readings on the rarer side when there are few of them.
pub fn summary(c: &Claim) -> String {
    let n = c.readings.len();
    let k = c.readings.iter().filter(|r| r.holds).count();
    if n == 0 {
        return "no readings".into();
    }
    if c.readings.iter().all(|r| r.reading.is_empty()) {
        return "no open choice of the paper enters this claim".into();
    }
    if k == n {
        return format!("holds under all {n} readings");
    }
    if k == 0 {
        return format!("fails under all {n} readings");
    }
    let mut parts = vec![format!("holds under {k} of {n}")];
    // The share that holds by each value of each choice, in the order the readings list them.
    let names: Vec<&String> = c.readings[0].reading.iter().map(|(n, _)| n).collect();
    for name in names {
        let mut values: Vec<&String> = Vec::new();
        for r in &c.readings {
            if let Some((_, v)) = r.reading.iter().find(|(m, _)| m == name)
                && !values.contains(&v)
            {
                values.push(v);
            }
        }
        if values.len() < 2 {
            continue;
        }
        let shares: Vec<String> = values
            .iter()
            .map(|v| {
                let with: Vec<_> = c
                    .readings
                    .iter()
                    .filter(|r| r.reading.iter().any(|(m, w)| m == name && w == *v))
                    .collect();
                format!(
                    "{v} {}/{}",
                    with.iter().filter(|r| r.holds).count(),
                    with.len()
                )
            })
            .collect();
        parts.push(format!("by {name}: {}", shares.join(", ")));
    }
    let (rare, word) = if k <= n - k {
        (true, "holds only under")
    } else {
        (false, "fails only under")
    };
    let listed: Vec<String> = c
        .readings
        .iter()
        .filter(|r| r.holds == rare)
        .map(|r| describe(&r.reading))
        .collect();
    if listed.len() <= 8 {
        parts.push(format!("{word}: {}", listed.join("; ")));
    }
    parts.join(". ")
}
