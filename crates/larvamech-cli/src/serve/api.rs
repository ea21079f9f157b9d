//! Requests in, errors out: a JSON body read into the CLI's own [`Config`] (the TOML file's
//! nested form) and resolved by the CLI's own code, and every failure as `{error, field}`.

use crate::config::{Config, ConfigError, Resolved};
use axum::Json;
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};
use std::path::Path;

/// The name a request's config goes by in messages that name a file.
const SOURCE: &str = "request";

/// A refused request: its status and `{error, field}`.
#[derive(Debug)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// The message (the CLI's, where the CLI has one).
    pub error: String,
    /// The config path of the offending value, where known.
    pub field: Option<String>,
}

impl ApiError {
    /// An error with a status, a message and a field.
    pub fn new(status: StatusCode, error: impl Into<String>, field: Option<String>) -> ApiError {
        ApiError {
            status,
            error: error.into(),
            field,
        }
    }

    /// A 400 from the CLI's config, sweep or run code. A [`ConfigError`] gives its field and its
    /// message without the file position (which would point into no file the client has);
    /// context added around it (`in run 3 of the sweep (…)`) is kept in front.
    pub fn from_report(report: &miette::Report) -> ApiError {
        let outer = report.to_string();
        let outer = outer
            .strip_prefix(&format!("{SOURCE}: "))
            .unwrap_or(&outer)
            .to_string();
        match report.downcast_ref::<ConfigError>() {
            Some(ce) => {
                let error = if outer == ce.to_string() || outer.ends_with(ce.reason()) {
                    ce.reason().to_string()
                } else {
                    format!("{outer}: {}", ce.reason())
                };
                ApiError::new(
                    StatusCode::BAD_REQUEST,
                    error,
                    ce.field().map(str::to_string),
                )
            }
            None => ApiError::new(StatusCode::BAD_REQUEST, outer, None),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (
            self.status,
            Json(json!({ "error": self.error, "field": self.field })),
        )
            .into_response()
    }
}

/// The body as JSON: refused (415) unless it says it is JSON, (400) unless it parses. Numbers
/// are read exactly (serde_json's `float_roundtrip`), as the TOML reader reads them.
pub fn json_body<T: serde::de::DeserializeOwned>(
    headers: &HeaderMap,
    body: &[u8],
) -> Result<T, ApiError> {
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let essence = content_type
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    if essence != "application/json" {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!(
                "the request body must be JSON, sent with Content-Type: application/json (got {:?})",
                content_type
            ),
            None,
        ));
    }
    serde_json::from_slice(body).map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            format!("the request body is not valid JSON: {e}"),
            None,
        )
    })
}

/// A config (the TOML file's nested form, as JSON) read and resolved by the CLI's own code.
pub fn resolve_config(value: Value) -> Result<Resolved, ApiError> {
    let config: Config = serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        ApiError::new(
            StatusCode::BAD_REQUEST,
            e.inner().to_string(),
            (path != ".").then_some(path),
        )
    })?;
    // No text: errors carry their field instead of a position in a file.
    config
        .resolve(Path::new(SOURCE), "")
        .map_err(|e| ApiError::from_report(&e))
}

/// A sweep request (a config with a `sweep` table, as in a sweep file) expanded into its
/// runs by the CLI's own code, each validated. Refused (413) before expansion when it has more
/// than `max_runs` runs.
///
/// The body is read straight into a TOML document, so that the axes keep the order they have
/// in the request (the first varies slowest), as in a sweep file.
pub fn resolve_sweep(
    value: toml::Value,
    max_runs: usize,
) -> Result<(crate::sweep_cmd::Plan, Vec<Resolved>), ApiError> {
    let count = planned_runs(&value);
    if count > max_runs as u128 {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!(
                "the sweep has {count} runs, over this server's limit of {max_runs} (larvamech serve --max-sweep-runs)"
            ),
            Some("sweep".into()),
        ));
    }
    let toml::Value::Table(document) = value else {
        return Err(ApiError::new(
            StatusCode::BAD_REQUEST,
            "the request body must be a JSON object: a config with a \"sweep\" table",
            None,
        ));
    };
    let file = Path::new(SOURCE);
    let (base, plan) = crate::sweep_cmd::split(document, file).map_err(|e| {
        let mut err = ApiError::from_report(&e);
        err.field.get_or_insert_with(|| "sweep".into());
        err
    })?;
    let runs = crate::sweep_cmd::resolve_runs(&base, &plan, file, "")
        .map_err(|e| ApiError::from_report(&e))?;
    Ok((plan, runs))
}

/// An upper bound on the runs of a sweep request, counted before anything is expanded (so a
/// huge grid costs nothing): each axis counts its list's length or its range's `num` (an
/// unusable axis counts 1: the expansion refuses it); a grid multiplies, a zip takes the
/// longest.
fn planned_runs(value: &toml::Value) -> u128 {
    let Some(sweep) = value.get("sweep").and_then(toml::Value::as_table) else {
        return 0;
    };
    let zip = sweep.get("mode").and_then(toml::Value::as_str) == Some("zip");
    let sizes = sweep
        .iter()
        .filter(|(k, _)| k.as_str() != "mode")
        .map(|(_, axis)| match axis {
            toml::Value::Array(values) => values.len().max(1) as u128,
            toml::Value::Table(range) => range
                .get("num")
                .and_then(toml::Value::as_integer)
                .map_or(1, |n| n.max(1) as u128),
            _ => 1,
        });
    if zip {
        sizes.max().unwrap_or(0)
    } else {
        sizes.fold(1u128, |n, s| n.saturating_mul(s))
    }
}
