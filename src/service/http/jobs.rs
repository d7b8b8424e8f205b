//! `/v1/jobs`: submit (idempotent), list, get, iterations (JSON/CSV), events (SSE), cancel,
//! delete. Every route is scoped by the caller's tenant: another tenant's job is 404.

use super::access::Caller;
use super::error::{body_rejection, parse_json, require_json, ApiError};
use super::AppState;
use crate::job::{JobCost, Validated};
use crate::service::db::{
    CancelOutcome, DeleteOutcome, Inserted, IterationRow, JobFilter, JobRow, JobState, NewJob,
};
use crate::spec::ValidationErrors;
use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{DefaultBodyLimit, Extension, Path, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::Deserialize;
use serde_json::{json, Map, Value};
use std::collections::BTreeSet;
use std::convert::Infallible;
use std::time::Duration;

pub fn router(state: AppState) -> Router {
    let limit = state.config.max_body_bytes;
    Router::new()
        .route("/v1/jobs", post(submit).get(list))
        .route("/v1/jobs/{id}", get(get_job).delete(delete_job))
        .route("/v1/jobs/{id}/iterations", get(iterations))
        .route("/v1/jobs/{id}/events", get(events))
        .route("/v1/jobs/{id}/cancel", post(cancel))
        .layer(DefaultBodyLimit::max(limit))
        .with_state(state)
}

fn rfc3339(ms: Option<i64>) -> Value {
    ms.and_then(chrono::DateTime::from_timestamp_millis)
        .map(|t| Value::String(t.to_rfc3339_opts(chrono::SecondsFormat::Millis, true)))
        .unwrap_or(Value::Null)
}

/// The public view of a job; `full` adds the spec and result.
pub fn job_view(j: &JobRow, full: bool) -> Value {
    let mut v = json!({
        "id": j.id,
        "kind": j.kind,
        "state": j.state.as_str(),
        "progress": j.progress,
        "progress_message": j.progress_message,
        "attempts": j.attempts,
        "max_attempts": j.max_attempts,
        "cancel_requested": j.cancel_requested,
        "created_at": rfc3339(Some(j.created_at)),
        "started_at": rfc3339(j.started_at),
        "finished_at": rfc3339(j.finished_at),
    });
    if let Some(t) = &j.tenant {
        v["tenant"] = json!(t);
    }
    if let Some(url) = &j.notify_url {
        v["notify"] = json!({"url": url, "state": j.webhook_state});
    }
    if let Some(e) = &j.error {
        v["error"] = e.clone();
    }
    if full {
        v["spec"] = j.spec.clone();
        if let Some(r) = &j.result {
            v["result"] = r.clone();
        }
    }
    v
}

fn location(id: &str) -> String {
    format!("/v1/jobs/{id}")
}

async fn submit(
    State(st): State<AppState>,
    Extension(caller): Extension<Caller>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    require_json(&headers)?;
    let body =
        body.map_err(|r| body_rejection(r, st.config.max_body_bytes, st.config.body_read_timeout))?;
    let key = match headers.get("idempotency-key") {
        None => None,
        Some(k) => {
            let k = k
                .to_str()
                .map_err(|_| ApiError::BadRequest("Idempotency-Key must be ASCII".into()))?;
            if k.is_empty() || k.len() > 255 {
                return Err(ApiError::BadRequest(
                    "Idempotency-Key must be 1 to 255 characters".into(),
                ));
            }
            Some(k.to_string())
        }
    };
    let mut spec = parse_json(&body)?;
    let notify_url = take_notify(&st, &caller, &mut spec)?;
    let (spec, validated) = validate_blocking(&st, spec).await?;
    check_cost(&st, &spec, &validated)?;
    if let Some(tenant) = caller.tenant() {
        check_tenant_budget(&st, tenant, &validated).await?;
    }
    let new = NewJob {
        id: uuid::Uuid::now_v7().to_string(),
        kind: validated.kind,
        spec,
        // Keys are per tenant: the stored key is scoped by the tenant's name.
        idempotency_key: key
            .as_ref()
            .map(|k| format!("{}/{k}", caller.tenant().unwrap_or("-"))),
        max_attempts: st.config.max_attempts,
        tenant: caller.tenant().map(str::to_string),
        key_id: caller.key_id().map(str::to_string),
        notify_url,
        max_queued: caller.tenant().map(|_| st.config.max_queued_per_tenant),
    };
    let job = match st.store.insert_job(&new).await? {
        Inserted::Created(job) => {
            metrics::counter!("rotoropt_jobs_submitted_total").increment(1);
            st.wake.notify_waiters();
            job
        }
        Inserted::Existing(job) if job.spec == new.spec && job.tenant == new.tenant => job,
        Inserted::Existing(_) => {
            return Err(ApiError::IdempotencyConflict(key.unwrap_or_default()))
        }
        Inserted::QuotaExceeded { queued, limit } => {
            return Err(ApiError::TooManyRequests {
                message: format!(
                    "the tenant has {queued} queued jobs, the limit is {limit} (--max-queued-per-tenant)"
                ),
                retry_after_s: 10,
            })
        }
    };
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location(&job.id))],
        Json(job_view(&job, false)),
    )
        .into_response())
}

/// Take the `notify` member out of the document (it is the service's, not the pipeline's):
/// `{"url": "http://host[:port]/path"}` with the host on `--webhook-allow`; webhooks need a
/// tenant (its secret signs the deliveries).
fn take_notify(
    st: &AppState,
    caller: &Caller,
    spec: &mut Value,
) -> Result<Option<String>, ApiError> {
    let Some(notify) = spec.as_object_mut().and_then(|m| m.remove("notify")) else {
        return Ok(None);
    };
    let invalid =
        |path: &str, message: String| ApiError::Validation(ValidationErrors::single(path, message));
    let url = notify
        .get("url")
        .and_then(Value::as_str)
        .filter(|_| notify.as_object().is_some_and(|m| m.len() == 1))
        .ok_or_else(|| invalid("/notify", "must be {\"url\": \"http://…\"}".into()))?;
    let host = crate::service::webhooks::host_of(url)
        .ok_or_else(|| invalid("/notify/url", "must be an http:// URL with a host".into()))?;
    if !st
        .config
        .webhook_allow
        .iter()
        .any(|h| h.eq_ignore_ascii_case(&host))
    {
        return Err(invalid(
            "/notify/url",
            format!("host `{host}` is not on the server's --webhook-allow list"),
        ));
    }
    if caller.tenant().is_none() {
        return Err(invalid(
            "/notify",
            "webhooks are signed with the tenant's secret: they need API keys".into(),
        ));
    }
    Ok(Some(url.to_string()))
}

/// A tenant's own budget for one job, when it has one (429: the job is larger than the
/// tenant may run).
async fn check_tenant_budget(st: &AppState, tenant: &str, v: &Validated) -> Result<(), ApiError> {
    let budget = st
        .store
        .tenant(tenant)
        .await?
        .and_then(|t| t.max_job_cpu_seconds);
    match budget {
        Some(b) if v.cost.cpu_seconds > b => Err(ApiError::TooManyRequests {
            message: format!(
                "the job's estimated {:.0} CPU seconds exceed the tenant's budget of {b:.0} per job",
                v.cost.cpu_seconds
            ),
            retry_after_s: 60,
        }),
        _ => Ok(()),
    }
}

/// Validate a job document on the blocking pool, at most one validation per core at a time:
/// validation is bounded but CPU work (parsing, the section constants), and the async runtime
/// must stay free for every other request.
pub(super) async fn validate_blocking(
    st: &AppState,
    spec: Value,
) -> Result<(Value, Validated), ApiError> {
    let _slot = st
        .inline_slots
        .clone()
        .acquire_owned()
        .await
        .map_err(|e| ApiError::Internal(e.to_string()))?;
    let runner = st.runner.clone();
    let (spec, outcome) = tokio::task::spawn_blocking(move || {
        let outcome =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| runner.validate(&spec)));
        (spec, outcome)
    })
    .await
    .map_err(|e| ApiError::Internal(format!("validation task: {e}")))?;
    match outcome {
        Ok(Ok(v)) => Ok((spec, v)),
        Ok(Err(errors)) => Err(ApiError::Validation(errors)),
        Err(_) => Err(ApiError::Internal("validation panicked".into())),
    }
}

/// The fields that drive a job's cost, named in a refusal (those present in the document).
const COST_FIELDS: &[&str] = &[
    "/sweep/values",
    "/optimizer/max_cycles",
    "/discretization/space_elements",
    "/discretization/time_elements",
    "/output/fan_omega_ratios",
    "/output/shape_stations",
    "/output/modes",
    "/settings/floquet/steps_per_period",
    "/settings/azimuth_samples",
];

/// Refuse (422) a job whose estimated CPU time or result size exceeds the configured limits,
/// naming the fields that drive the estimate.
fn check_cost(st: &AppState, spec: &Value, v: &Validated) -> Result<(), ApiError> {
    let JobCost {
        cpu_seconds,
        result_bytes,
        ..
    } = v.cost;
    let limits = &st.config;
    let mut problems = Vec::new();
    if cpu_seconds > limits.max_job_cpu_seconds {
        problems.push(format!(
            "estimated {cpu_seconds:.0} CPU seconds exceed the limit of {:.0} (--max-job-cpu-seconds)",
            limits.max_job_cpu_seconds
        ));
    }
    if result_bytes > limits.max_result_bytes {
        problems.push(format!(
            "the estimated result of {:.1} MB exceeds the limit of {:.1} MB (--max-result-bytes)",
            result_bytes / 1e6,
            limits.max_result_bytes / 1e6
        ));
    }
    if problems.is_empty() {
        return Ok(());
    }
    let resolved = crate::spec::presets::resolve(spec).unwrap_or_else(|_| spec.clone());
    let mut paths: Vec<&str> = COST_FIELDS
        .iter()
        .copied()
        .filter(|p| resolved.pointer(p).is_some())
        .collect();
    if paths.is_empty() {
        paths.push("");
    }
    let mut errors = ValidationErrors::new();
    for p in paths {
        for m in &problems {
            errors.push(p, m.clone());
        }
    }
    Err(ApiError::Validation(errors))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ListQuery {
    state: Option<String>,
    kind: Option<String>,
    cursor: Option<String>,
    limit: Option<i64>,
    /// Admins only: one tenant's jobs.
    tenant: Option<String>,
}

async fn list(
    State(st): State<AppState>,
    Extension(caller): Extension<Caller>,
    q: Result<Query<ListQuery>, QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let state = match q.state.as_deref() {
        None => None,
        Some(s) => Some(JobState::parse(s).ok_or_else(|| {
            ApiError::BadRequest(format!(
                "state must be one of queued, running, retrying, succeeded, failed, cancelled; got `{}`",
                s.chars().take(64).collect::<String>()
            ))
        })?),
    };
    if let Some(k) = q.kind.as_deref() {
        if !crate::job::KINDS.contains(&k) {
            return Err(ApiError::BadRequest(format!(
                "kind must be one of {}; got `{}`",
                crate::job::KINDS.join(", "),
                k.chars().take(64).collect::<String>()
            )));
        }
    }
    let limit = q.limit.unwrap_or(50);
    if !(1..=500).contains(&limit) {
        return Err(ApiError::BadRequest(
            "limit must be between 1 and 500".into(),
        ));
    }
    let tenant = match (caller.sees_all(), q.tenant) {
        (true, t) => t,
        (false, Some(_)) => {
            return Err(ApiError::Forbidden(
                "only admin keys may filter by tenant".into(),
            ))
        }
        (false, None) => caller.tenant().map(str::to_string),
    };
    let filter = JobFilter {
        state,
        kind: q.kind,
        before: q.cursor,
        limit,
        tenant,
    };
    let jobs = st.store.list_jobs(&filter).await?;
    let next = if jobs.len() as i64 == limit {
        jobs.last().map(|j| Value::String(j.id.clone()))
    } else {
        None
    };
    Ok(Json(json!({
        "jobs": jobs.iter().map(|j| job_view(j, false)).collect::<Vec<_>>(),
        "next_cursor": next.unwrap_or(Value::Null),
    })))
}

/// The job, if the caller may see it (another tenant's job is "not found").
async fn fetch(st: &AppState, caller: &Caller, id: &str) -> Result<JobRow, ApiError> {
    st.store
        .get_job(id)
        .await?
        .filter(|j| caller.may_see(j.tenant.as_deref()))
        .ok_or_else(|| ApiError::NotFound(format!("job {id}")))
}

async fn get_job(
    State(st): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    let job = fetch(&st, &caller, &id).await?;
    let mut v = job_view(&job, true);
    if job.notify_url.is_some() {
        let deliveries: Vec<Value> = st
            .store
            .deliveries(&id)
            .await?
            .into_iter()
            .map(|d| json!({"attempt": d.attempt, "status_code": d.status_code, "error": d.error, "at": rfc3339(Some(d.at))}))
            .collect();
        v["notify"]["deliveries"] = json!(deliveries);
    }
    if caller.0.as_ref().is_some_and(|p| p.is_admin()) {
        let audit: Vec<Value> = st
            .store
            .audit(&id)
            .await?
            .into_iter()
            .map(|a| json!({"action": a.action, "tenant": a.tenant, "key_id": a.key_id, "at": rfc3339(Some(a.at))}))
            .collect();
        v["audit"] = json!(audit);
        v["key_id"] = json!(job.key_id);
    }
    Ok(Json(v))
}

/// `DELETE /v1/jobs/{id}`: a finished job goes, with its iterations and events (204); its
/// audit entries stay. A job still queued or running is 409: cancel it first.
async fn delete_job(
    State(st): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let job = fetch(&st, &caller, &id).await?;
    match st.store.delete_job(&id).await? {
        DeleteOutcome::NotFound => Err(ApiError::NotFound(format!("job {id}"))),
        DeleteOutcome::NotTerminal(s) => Err(ApiError::NotFinished(id, s.as_str().into())),
        DeleteOutcome::Deleted => {
            st.store
                .record_audit(&id, job.tenant.as_deref(), caller.key_id(), "deleted")
                .await?;
            Ok(StatusCode::NO_CONTENT.into_response())
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct IterQuery {
    after: Option<i64>,
    limit: Option<i64>,
}

async fn iterations(
    State(st): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
    headers: HeaderMap,
    q: Result<Query<IterQuery>, QueryRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let limit = q.limit.unwrap_or(100);
    if !(1..=1000).contains(&limit) {
        return Err(ApiError::BadRequest(
            "limit must be between 1 and 1000".into(),
        ));
    }
    fetch(&st, &caller, &id).await?;
    let rows = st.store.list_iterations(&id, q.after, limit).await?;
    let next_after = if rows.len() as i64 == limit {
        rows.last().map(|r| r.iteration)
    } else {
        None
    };
    let wants_csv = headers
        .get(header::ACCEPT)
        .and_then(|a| a.to_str().ok())
        .is_some_and(|a| a.contains("text/csv"));
    if wants_csv {
        let mut resp = (
            [(header::CONTENT_TYPE, "text/csv; charset=utf-8")],
            iterations_csv(&rows),
        )
            .into_response();
        if let Some(n) = next_after {
            if let Ok(v) = n.to_string().parse() {
                resp.headers_mut().insert("x-next-after", v);
            }
        }
        return Ok(resp);
    }
    let items: Vec<Value> = rows
        .iter()
        .map(|r| {
            json!({
                "iteration": r.iteration,
                "record": r.record,
                "attempt": r.attempt,
                "worker_id": r.worker_id,
                "created_at": rfc3339(Some(r.created_at)),
            })
        })
        .collect();
    Ok(Json(json!({ "iterations": items, "next_after": next_after })).into_response())
}

/// Flatten a record into `a.b.c → scalar` columns (arrays and leaves as JSON text).
fn flatten(prefix: &str, v: &Value, out: &mut Map<String, Value>) {
    match v {
        Value::Object(m) if !m.is_empty() => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, x, out);
            }
        }
        other => {
            let key = if prefix.is_empty() { "record" } else { prefix };
            out.insert(key.to_string(), other.clone());
        }
    }
}

fn csv_field(v: &Value) -> String {
    let s = match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        Value::Number(n) => n.to_string(),
        Value::Bool(b) => b.to_string(),
        other => other.to_string(),
    };
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

/// CSV of iterations: `iteration` then the union of the records' flattened keys, sorted.
fn iterations_csv(rows: &[IterationRow]) -> String {
    let flat: Vec<Map<String, Value>> = rows
        .iter()
        .map(|r| {
            let mut m = Map::new();
            flatten("", &r.record, &mut m);
            m
        })
        .collect();
    let cols: BTreeSet<&str> = flat
        .iter()
        .flat_map(|m| m.keys().map(String::as_str))
        .filter(|k| *k != "iteration")
        .collect();
    let mut out = String::from("iteration");
    for c in &cols {
        out.push(',');
        out.push_str(&csv_field(&Value::String((*c).to_string())));
    }
    out.push('\n');
    for (r, m) in rows.iter().zip(&flat) {
        out.push_str(&r.iteration.to_string());
        for c in &cols {
            out.push(',');
            out.push_str(&m.get(*c).map(csv_field).unwrap_or_default());
        }
        out.push('\n');
    }
    out
}

/// SSE: every stored event of the job after `Last-Event-ID` (replay), then live ones (polled
/// from the event log, so events written by workers in other processes arrive too), until the
/// job's terminal state event. A stream whose job is already terminal and has nothing after
/// `Last-Event-ID` ends at once (what a browser's EventSource asks on reconnect); every stream
/// ends at shutdown. The poll backs off from 100 ms to 1 s while nothing happens.
async fn events(
    State(st): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let after: i64 = match headers.get("last-event-id") {
        None => 0,
        Some(v) => v
            .to_str()
            .ok()
            .and_then(|s| s.trim().parse().ok())
            .filter(|n: &i64| *n >= 0)
            .ok_or_else(|| {
                ApiError::BadRequest("Last-Event-ID must be a non-negative integer".into())
            })?,
    };
    fetch(&st, &caller, &id).await?;
    let permit = st
        .event_streams
        .clone()
        .try_acquire_owned()
        .map_err(|_| ApiError::Busy("too many open event streams".into()))?;
    let store = st.store.clone();
    let mut shutdown = st.shutdown.clone();
    let stream = async_stream::stream! {
        let _permit = permit;
        let mut last = after;
        let mut idle = Duration::from_millis(100);
        loop {
            if *shutdown.borrow() {
                break;
            }
            let batch = match store.events_after(&id, last, 500).await {
                Ok(b) => b,
                Err(e) => {
                    tracing::warn!(error = %e, "event poll failed");
                    tokio::time::sleep(Duration::from_millis(500)).await;
                    continue;
                }
            };
            let mut done = false;
            let empty = batch.is_empty();
            for e in batch {
                last = e.seq;
                if e.event == "state" {
                    let terminal = serde_json::from_str::<Value>(&e.data)
                        .ok()
                        .and_then(|d| d.get("state").and_then(Value::as_str).and_then(JobState::parse))
                        .is_some_and(JobState::is_terminal);
                    done |= terminal;
                }
                yield Ok::<Event, Infallible>(
                    Event::default().id(e.seq.to_string()).event(e.event).data(e.data),
                );
            }
            if done {
                break;
            }
            if empty {
                // Nothing after `last`: if the job is terminal, its state event (written in the
                // same transaction as the state) is at or before `last`, and nothing will follow.
                match store.job_state(&id).await {
                    Ok(Some(s)) if s.is_terminal() => {
                        // One more read closes the window between the two queries.
                        match store.events_after(&id, last, 1).await {
                            Ok(b) if b.is_empty() => break,
                            _ => continue,
                        }
                    }
                    Ok(None) => break,
                    _ => {}
                }
                tokio::select! {
                    _ = tokio::time::sleep(idle) => {}
                    _ = shutdown.changed() => break,
                }
                idle = (idle * 2).min(Duration::from_secs(1));
            } else {
                idle = Duration::from_millis(100);
            }
        }
    };
    Ok(Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response())
}

async fn cancel(
    State(st): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let job = fetch(&st, &caller, &id).await?;
    let outcome = st.store.request_cancel(&id).await?;
    if matches!(outcome, CancelOutcome::Accepted(_)) {
        st.store
            .record_audit(&id, job.tenant.as_deref(), caller.key_id(), "cancelled")
            .await?;
    }
    if let CancelOutcome::Accepted(j) = &outcome {
        if j.state == JobState::Running {
            // A job this process runs stops at its next check, without waiting for the poll.
            st.running.cancel(&j.id);
        }
    }
    match outcome {
        CancelOutcome::NotFound => Err(ApiError::NotFound(format!("job {id}"))),
        CancelOutcome::Finished(j) => Err(ApiError::AlreadyFinished(
            j.id.clone(),
            j.state.as_str().into(),
        )),
        CancelOutcome::Accepted(j) => {
            Ok((StatusCode::ACCEPTED, Json(job_view(&j, false))).into_response())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_flattens_and_quotes() {
        let rows = vec![
            IterationRow {
                iteration: 0,
                record: json!({"theta1": 10.0, "section": {"EA": 1.5}, "note": "a,b"}),
                worker_id: "w".into(),
                attempt: 1,
                created_at: 0,
            },
            IterationRow {
                iteration: 1,
                record: json!({"theta1": 20.0}),
                worker_id: "w".into(),
                attempt: 1,
                created_at: 0,
            },
        ];
        let csv = iterations_csv(&rows);
        assert_eq!(
            csv,
            "iteration,note,section.EA,theta1\n0,\"a,b\",1.5,10.0\n1,,,20.0\n"
        );
    }
}
