//! The HTTP routes: the page, and the JSON API it uses (which scripts can use too).
//!
//! | route | what |
//! |---|---|
//! | `GET /` and its assets | the explorer |
//! | `GET /api/meta` | version, topologies, schemes, limits, presets |
//! | `POST /api/run` | a config → `{summary, segments, friction, samples, energy}` |
//! | `POST /api/run/files/{name}` | a config → one of `larvamech run`'s files |
//! | `POST /api/config/toml` | a config → the resolved config as a TOML file |
//! | `POST /api/sweep` | a sweep (config + `sweep` table) → `{id, runs, columns}` (202) |
//! | `GET /api/sweep/{id}/events` | Server-Sent Events: `progress`, `row`, `done` |
//! | `GET /api/sweep/{id}/runs.csv` | the rows so far, as `larvamech sweep` writes them |
//! | `GET /api/sweep/{id}` | `{id, status, done, total, error}`: where it is, without listening |
//! | `DELETE /api/sweep/{id}` | cancels it |

use super::api::{self, ApiError};
use super::assets;
use super::jobs::{CancelOnDrop, Done, Jobs, Sweep};
use axum::Router;
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, Uri, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Json, Response};
use axum::routing::{get, post};
use futures_util::stream::{self, Stream};
use serde_json::{Value, json};
use std::collections::VecDeque;
use std::convert::Infallible;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tokio::sync::watch;

/// The whole application.
pub fn router(jobs: Jobs) -> Router {
    Router::new()
        .route("/api/meta", get(meta))
        .route("/api/run", post(run))
        .route("/api/run/files/{name}", post(run_file))
        .route("/api/config/toml", post(config_toml))
        .route("/api/sweep", post(sweep))
        .route("/api/sweep/{id}", get(sweep_status).delete(cancel_sweep))
        .route("/api/sweep/{id}/events", get(events))
        .route("/api/sweep/{id}/runs.csv", get(runs_csv))
        .fallback(asset)
        .with_state(jobs)
}

/// Reads a JSON body of at most `--max-body` bytes.
async fn read_json<T: serde::de::DeserializeOwned>(
    jobs: &Jobs,
    headers: &HeaderMap,
    body: Body,
) -> Result<T, ApiError> {
    let max = jobs.limits().max_body;
    let bytes = axum::body::to_bytes(body, max).await.map_err(|_| {
        ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!(
                "the request body is over this server's limit of {max} bytes (larvamech serve --max-body)"
            ),
            None,
        )
    })?;
    api::json_body(headers, &bytes)
}

async fn asset(uri: Uri) -> Response {
    match assets::get(uri.path()) {
        Some((content_type, bytes)) => (
            [
                (header::CONTENT_TYPE, HeaderValue::from_static(content_type)),
                (header::CACHE_CONTROL, HeaderValue::from_static("no-cache")),
            ],
            bytes,
        )
            .into_response(),
        None => ApiError::new(
            StatusCode::NOT_FOUND,
            format!("nothing at {}", uri.path()),
            None,
        )
        .into_response(),
    }
}

async fn meta(State(jobs): State<Jobs>) -> Result<Json<Value>, ApiError> {
    let l = jobs.limits();
    let mut presets = Vec::new();
    for (id, title, text) in assets::PRESETS {
        let config: crate::config::Config = toml::from_str(text).map_err(|e| {
            ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                format!("preset {id}: {e}"),
                None,
            )
        })?;
        presets.push(json!({ "id": id, "title": title, "config": config }));
    }
    Ok(Json(json!({
        "program": "larvamech",
        "version": larvamech::VERSION,
        "topologies": larvamech::Topology::ALL.iter().map(|t| t.name()).collect::<Vec<_>>(),
        "schemes": ["euler", "symplectic", "exact"],
        "limits": {
            "max_nodes": l.max_nodes,
            "max_steps": l.max_steps,
            "max_samples": l.max_samples,
            "max_sweep_runs": l.max_sweep_runs,
            "max_sweep_work": l.max_sweep_work,
            "max_jobs": l.max_jobs,
            "max_queue": l.max_queue,
            "max_body": l.max_body,
        },
        "presets": presets,
    })))
}

async fn run(
    State(jobs): State<Jobs>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let value: Value = read_json(&jobs, &headers, body).await?;
    let resolved = api::resolve_config(value)?;
    jobs.limits().check_run(&resolved, true)?;
    let ticket = jobs.admit()?;
    // Dropped with this future when the client goes away: the run stops at its next sample.
    let cancel = Arc::new(AtomicBool::new(false));
    let _guard = CancelOnDrop(cancel.clone());
    match jobs.run(ticket, resolved, cancel).await? {
        Some(out) => Ok(Json(out).into_response()),
        None => Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "the run was cancelled",
            None,
        )),
    }
}

/// The files `larvamech run` writes, by name.
const RUN_FILES: [(&str, &str); 4] = [
    ("summary.json", "application/json"),
    ("trajectory.csv", "text/csv; charset=utf-8"),
    ("tensions.csv", "text/csv; charset=utf-8"),
    ("trajectory.npz", "application/octet-stream"),
];

async fn run_file(
    State(jobs): State<Jobs>,
    Path(name): Path<String>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let Some(&(name, content_type)) = RUN_FILES.iter().find(|(n, _)| *n == name) else {
        return Err(ApiError::new(
            StatusCode::NOT_FOUND,
            format!(
                "no run file {name:?}: expected one of {}",
                RUN_FILES.map(|(n, _)| n).join(", ")
            ),
            None,
        ));
    };
    let value: Value = read_json(&jobs, &headers, body).await?;
    let resolved = api::resolve_config(value)?;
    jobs.limits().check_run(&resolved, true)?;
    crate::run_cmd::check_recording_size(&resolved).map_err(|e| ApiError::from_report(&e))?;
    let ticket = jobs.admit()?;
    let bytes = jobs
        .blocking(ticket, move || super::jobs::run_file(&resolved, name))
        .await??;
    Ok(download(name, content_type, bytes))
}

fn download(name: &str, content_type: &'static str, bytes: Vec<u8>) -> Response {
    let disposition = format!("attachment; filename=\"{name}\"");
    (
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(content_type)),
            (
                header::CONTENT_DISPOSITION,
                HeaderValue::from_str(&disposition).expect("a plain file name"),
            ),
        ],
        bytes,
    )
        .into_response()
}

async fn config_toml(
    State(jobs): State<Jobs>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let value: Value = read_json(&jobs, &headers, body).await?;
    let resolved = api::resolve_config(value)?;
    let text = toml::to_string(&resolved.config).map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("cannot write the config as TOML: {e}"),
            None,
        )
    })?;
    Ok(download(
        "config.toml",
        "application/toml",
        text.into_bytes(),
    ))
}

async fn sweep(
    State(jobs): State<Jobs>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let value: toml::Value = read_json(&jobs, &headers, body).await?;
    let limits = jobs.limits().clone();
    // Expanding and validating a few thousand runs is CPU work too.
    let (plan, runs) = tokio::task::spawn_blocking(move || {
        let (plan, runs) = api::resolve_sweep(value, limits.max_sweep_runs)?;
        for r in &runs {
            limits.check_run(r, false)?;
        }
        limits.check_sweep_work(&runs)?;
        Ok::<_, ApiError>((plan, runs))
    })
    .await
    .map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the sweep could not be checked: {e}"),
            None,
        )
    })??;
    let ticket = jobs.admit()?;
    let job = jobs.start_sweep(ticket, plan, runs);
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({ "id": job.id, "runs": job.total, "columns": job.header })),
    )
        .into_response())
}

fn find_sweep(jobs: &Jobs, id: &str) -> Result<Arc<Sweep>, ApiError> {
    id.parse::<u64>()
        .ok()
        .and_then(|id| jobs.sweep(id))
        .ok_or_else(|| ApiError::new(StatusCode::NOT_FOUND, format!("no sweep {id:?}"), None))
}

/// A sweep's status as the API names it (`running`, `completed`, `cancelled`, `failed`) and
/// its error, if it failed: what `GET /api/sweep/{id}` and the `done` event say.
fn status_of(done: Option<&Done>) -> (&'static str, Option<String>) {
    match done {
        None => ("running", None),
        Some(Done::Completed) => ("completed", None),
        Some(Done::Cancelled) => ("cancelled", None),
        Some(Done::Failed(e)) => ("failed", Some(e.clone())),
    }
}

/// Where a sweep is, read without becoming one of its listeners (a listener that leaves last
/// cancels it).
async fn sweep_status(
    State(jobs): State<Jobs>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let job = find_sweep(&jobs, &id)?;
    let st = job.lock();
    let (status, error) = status_of(st.done.as_ref());
    let body = json!({ "id": job.id, "status": status, "done": st.rows.len(), "total": job.total, "error": error });
    drop(st);
    Ok(Json(body).into_response())
}

async fn cancel_sweep(
    State(jobs): State<Jobs>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let job = find_sweep(&jobs, &id)?;
    job.cancel();
    let done = job.lock().rows.len();
    Ok(Json(json!({ "id": job.id, "status": "cancelled", "done": done })).into_response())
}

async fn runs_csv(State(jobs): State<Jobs>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let job = find_sweep(&jobs, &id)?;
    let rows = job.lock().rows.clone();
    let header = job.header.clone();
    let bytes = tokio::task::spawn_blocking(move || {
        super::jobs::in_temp_dir("runs.csv", |dir| {
            dir.write_csv("runs.csv", &header, &rows).map(|_| ())
        })
    })
    .await
    .map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("cannot write runs.csv: {e}"),
            None,
        )
    })??;
    Ok(download("runs.csv", "text/csv; charset=utf-8", bytes))
}

/// A `runs.csv` row as JSON: numbers as numbers (integers as integers), `true`/`false` as booleans, empty as null,
/// anything else (status, a topology) as text.
fn row_json(header: &[String], row: &[String]) -> Value {
    let fields = header.iter().zip(row).map(|(name, text)| {
        let value = match text.as_str() {
            "" => Value::Null,
            "true" => Value::Bool(true),
            "false" => Value::Bool(false),
            t => match (t.parse::<i64>(), t.parse::<f64>()) {
                (Ok(i), _) => json!(i),
                (_, Ok(v)) if v.is_finite() => json!(v),
                _ => Value::String(t.to_string()),
            },
        };
        (name.clone(), value)
    });
    Value::Object(fields.collect())
}

/// Counts an event stream; the last one to close cancels a sweep that has not finished.
struct Listener(Arc<Sweep>);

impl Drop for Listener {
    fn drop(&mut self) {
        if self.0.listeners.fetch_sub(1, Ordering::SeqCst) == 1 && !self.0.is_done() {
            self.0.cancel();
        }
    }
}

struct Cursor {
    listener: Listener,
    sent: usize,
    pending: VecDeque<Event>,
    changed: watch::Receiver<u64>,
    finished: bool,
}

async fn events(
    State(jobs): State<Jobs>,
    Path(id): Path<String>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let job = find_sweep(&jobs, &id)?;
    job.listeners.fetch_add(1, Ordering::SeqCst);
    let first = Event::default()
        .event("progress")
        .data(json!({ "done": 0, "total": job.total, "columns": job.header }).to_string());
    let cursor = Cursor {
        changed: job.subscribe(),
        listener: Listener(job),
        sent: 0,
        pending: VecDeque::from([first]),
        finished: false,
    };
    let stream = stream::unfold(cursor, |mut c| async move {
        loop {
            if let Some(event) = c.pending.pop_front() {
                return Some((Ok(event), c));
            }
            if c.finished {
                return None;
            }
            let job = c.listener.0.clone();
            {
                let st = job.lock();
                if st.rows.len() > c.sent {
                    for row in &st.rows[c.sent..] {
                        let data = row_json(&job.header, row).to_string();
                        c.pending
                            .push_back(Event::default().event("row").data(data));
                    }
                    c.sent = st.rows.len();
                    let progress = json!({ "done": c.sent, "total": job.total });
                    c.pending.push_back(
                        Event::default()
                            .event("progress")
                            .data(progress.to_string()),
                    );
                    continue;
                }
                if st.done.is_some() {
                    let (status, error) = status_of(st.done.as_ref());
                    let data = json!({ "status": status, "done": c.sent, "total": job.total, "error": error });
                    c.pending
                        .push_back(Event::default().event("done").data(data.to_string()));
                    c.finished = true;
                    continue;
                }
            }
            if c.changed.changed().await.is_err() {
                c.finished = true;
            }
        }
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()))
}
