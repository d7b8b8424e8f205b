//! The HTTP API v1 (DESIGN.md §3.5; `api/openapi.yaml`). This file is the map of the API:
//! each resource module owns its `router()`, handlers are thin (parse → call → map), and every
//! error is an [`ApiError`] answered as `application/problem+json`.
//!
//! Every request passes the same guards (outermost first): metrics with a closed label set, the
//! request timeout (503), the request-target length (414), content negotiation (406), and the
//! body read timeout (408). The connection-level limits (header read timeout, connection count,
//! shutdown deadline) are in [`server`]. docs/service.md lists every limit with its flag.

mod access;
pub mod error;
mod jobs;
mod negotiate;
mod ops;
mod presets;
mod sections;
pub mod server;

pub use error::ApiError;
pub use jobs::job_view;

use crate::service::config::Config;
use crate::service::db::Store;
use crate::service::jobs::{JobRunner, RunningJobs};
use axum::extract::{MatchedPath, Request, State};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::Router;
use metrics_exporter_prometheus::{PrometheusBuilder, PrometheusHandle};
use std::sync::{Arc, OnceLock};
use tokio::sync::{watch, Notify, Semaphore};

/// Shared state of every handler.
#[derive(Clone)]
pub struct AppState {
    pub store: Store,
    pub runner: Arc<dyn JobRunner>,
    pub config: Arc<Config>,
    /// Wakes this process's idle workers when a job is queued.
    pub wake: Arc<Notify>,
    /// Bounds concurrent blocking work of handlers (validation, synchronous section
    /// evaluations): one per core.
    pub inline_slots: Arc<Semaphore>,
    /// Bounds open event streams.
    pub event_streams: Arc<Semaphore>,
    /// The jobs this process is running, to raise their cancel flag at once.
    pub running: RunningJobs,
    /// Turns true at shutdown: event streams end.
    pub shutdown: watch::Receiver<bool>,
    pub metrics: PrometheusHandle,
    /// When requests need a key.
    pub auth: Arc<access::AuthPolicy>,
    /// Per-key request rate limit.
    pub limiter: Arc<access::RateLimiter>,
}

impl AppState {
    /// The request guards' shared state for a process with this configuration.
    pub fn access(config: &Config) -> (Arc<access::AuthPolicy>, Arc<access::RateLimiter>) {
        (
            Arc::new(access::AuthPolicy::new(
                config.auth,
                config.binds_loopback(),
            )),
            Arc::new(access::RateLimiter::default()),
        )
    }
}

/// Longest request target accepted (path and query), bytes.
pub const MAX_URI_BYTES: usize = 8 << 10;

/// Every (method, path) the router serves; `tests/api.rs` checks it equals the OpenAPI
/// document's operations, and that each is routed.
pub const ROUTES: &[(&str, &str)] = &[
    ("POST", "/v1/jobs"),
    ("GET", "/v1/jobs"),
    ("GET", "/v1/jobs/{id}"),
    ("GET", "/v1/jobs/{id}/iterations"),
    ("GET", "/v1/jobs/{id}/events"),
    ("POST", "/v1/jobs/{id}/cancel"),
    ("DELETE", "/v1/jobs/{id}"),
    ("GET", "/v1/presets"),
    ("GET", "/v1/presets/{name}"),
    ("POST", "/v1/sections/evaluate"),
    ("GET", "/healthz"),
    ("GET", "/readyz"),
    ("GET", "/metrics"),
    ("GET", "/openapi.json"),
];

/// The whole API.
pub fn router(state: AppState) -> Router {
    let body_timeout = state.config.body_read_timeout;
    let cors = cors_layer(&state.config);
    Router::new()
        .merge(jobs::router(state.clone()))
        .merge(presets::router(state.clone()))
        .merge(sections::router(state.clone()))
        .merge(ops::router(state.clone()))
        .fallback(|| async { ApiError::NotFound("route".into()) })
        .method_not_allowed_fallback(|| async { ApiError::MethodNotAllowed })
        .layer(tower_http::timeout::RequestBodyTimeoutLayer::new(
            body_timeout,
        ))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            access::authenticate,
        ))
        .layer(middleware::from_fn(negotiate::accept))
        .layer(middleware::from_fn_with_state(state, guard))
        .layer(middleware::from_fn(track))
        .layer(cors)
}

/// CORS for the allow-listed browser origins (`--cors-origin`); none by default, so a browser
/// on another origin gets no access. Preflight requests are answered for the API's methods and
/// headers, and `Location` is exposed.
fn cors_layer(config: &Config) -> tower_http::cors::CorsLayer {
    use axum::http::{header, HeaderValue, Method};
    use tower_http::cors::{AllowOrigin, CorsLayer};
    let origins: Vec<HeaderValue> = config
        .cors_origins
        .iter()
        .filter_map(|o| HeaderValue::from_str(o).ok())
        .collect();
    CorsLayer::new()
        .allow_origin(AllowOrigin::list(origins))
        .allow_methods([Method::GET, Method::POST, Method::DELETE])
        .allow_headers([
            header::AUTHORIZATION,
            header::CONTENT_TYPE,
            header::ACCEPT,
            header::IF_NONE_MATCH,
            header::HeaderName::from_static("idempotency-key"),
            header::HeaderName::from_static("last-event-id"),
        ])
        .expose_headers([header::LOCATION, header::RETRY_AFTER, header::ETAG])
        .max_age(std::time::Duration::from_secs(600))
}

/// The request-target limit and the request timeout. The timeout covers the handler until its
/// response head: an event stream counts until its headers are sent, then streams on.
async fn guard(State(st): State<AppState>, req: Request, next: Next) -> Response {
    let target = req.uri().path_and_query().map_or(0, |p| p.as_str().len());
    if target > MAX_URI_BYTES {
        return ApiError::UriTooLong(MAX_URI_BYTES).into_response();
    }
    let limit = st.config.request_timeout;
    match tokio::time::timeout(limit, next.run(req)).await {
        Ok(resp) => resp,
        Err(_) => ApiError::Timeout(limit.as_secs().max(1)).into_response(),
    }
}

/// The `method` label of the request metrics: a closed set, so that made-up methods cannot
/// grow `/metrics` without bound.
fn method_label(m: &axum::http::Method) -> &'static str {
    use axum::http::Method;
    match *m {
        Method::GET => "GET",
        Method::POST => "POST",
        Method::PUT => "PUT",
        Method::DELETE => "DELETE",
        Method::PATCH => "PATCH",
        Method::HEAD => "HEAD",
        Method::OPTIONS => "OPTIONS",
        _ => "other",
    }
}

/// The process-wide Prometheus recorder (installed once; later apps in the same process, as
/// in tests, share it).
pub fn metrics_handle() -> PrometheusHandle {
    static HANDLE: OnceLock<PrometheusHandle> = OnceLock::new();
    HANDLE
        .get_or_init(|| {
            let recorder = PrometheusBuilder::new().build_recorder();
            let handle = recorder.handle();
            if metrics::set_global_recorder(recorder).is_err() {
                tracing::warn!("a metrics recorder was already installed; /metrics stays empty");
            }
            handle
        })
        .clone()
}

/// Count requests and time them per matched route.
async fn track(req: Request, next: Next) -> Response {
    // Route templates (`/v1/jobs/{id}`), never the raw path: the label set stays closed.
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string())
        .unwrap_or_else(|| "unmatched".to_string());
    let method = method_label(req.method());
    let start = std::time::Instant::now();
    let resp = next.run(req).await;
    let status = resp.status().as_u16().to_string();
    metrics::counter!("rotoropt_http_requests_total", "method" => method, "route" => route.clone(), "status" => status)
        .increment(1);
    metrics::histogram!("rotoropt_http_request_seconds", "method" => method, "route" => route)
        .record(start.elapsed().as_secs_f64());
    resp
}

/// The OpenAPI document, parsed from the embedded YAML.
pub fn openapi_document() -> Result<serde_json::Value, serde_yaml::Error> {
    serde_yaml::from_str(include_str!("../../../api/openapi.yaml"))
}
