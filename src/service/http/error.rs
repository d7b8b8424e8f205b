//! The API's one error enum → RFC 9457 `application/problem+json` with a stable kebab-case
//! `code`. Internal errors are logged and answered with a generic 500 that leaks nothing.

use crate::spec::{FieldError, ValidationErrors};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::{json, Value};

#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The document parsed but is not a valid job (422, `validation-failed`).
    #[error("the document is invalid")]
    Validation(ValidationErrors),
    /// The body is not JSON (400, `malformed-json`).
    #[error("malformed JSON at line {line}, column {column}: {message}")]
    MalformedJson {
        message: String,
        line: usize,
        column: usize,
    },
    /// A query parameter or header is wrong (400, `invalid-request`).
    #[error("{0}")]
    BadRequest(String),
    #[error("{0} not found")]
    NotFound(String),
    /// The same Idempotency-Key was used with a different body (409).
    #[error("Idempotency-Key `{0}` was already used with a different request body")]
    IdempotencyConflict(String),
    /// Cancel of a job that already succeeded or failed (409).
    #[error("job {0} already finished as {1}")]
    AlreadyFinished(String, String),
    #[error("request body larger than {0} bytes")]
    PayloadTooLarge(usize),
    #[error("unsupported media type: {0}")]
    UnsupportedMediaType(String),
    #[error("method not allowed")]
    MethodNotAllowed,
    /// A synchronous evaluation failed numerically (422 with the job's code).
    #[error("{message}")]
    Job {
        code: String,
        message: String,
        details: Value,
    },
    #[error("database unavailable")]
    Unavailable,
    /// The store is busy (a lock held elsewhere, the pool exhausted) or too many requests of
    /// this kind are in flight: retry after `Retry-After` seconds (503).
    #[error("{0}; retry later")]
    Busy(String),
    /// The request took longer than the request timeout (503, `Retry-After`).
    #[error("the request took longer than {0} s")]
    Timeout(u64),
    /// The client took too long to send the body (408).
    #[error("the request body was not received within {0} s")]
    BodyTimeout(u64),
    /// No representation the client accepts (406).
    #[error("cannot answer with any of `{0}`; this route offers {1}")]
    NotAcceptable(String, String),
    /// The request target is longer than the limit (414).
    #[error("request target longer than {0} bytes")]
    UriTooLong(usize),
    /// No valid API key (401, `WWW-Authenticate: Bearer`).
    #[error("{0}")]
    Unauthorized(&'static str),
    /// The key may not do this (403).
    #[error("{0}")]
    Forbidden(String),
    /// A quota or the rate limit (429, `Retry-After`).
    #[error("{message}")]
    TooManyRequests { message: String, retry_after_s: u64 },
    /// The job is still running (409 for DELETE).
    #[error("job {0} is {1}; cancel it first, only finished jobs can be deleted")]
    NotFinished(String, String),
    #[error("internal error: {0}")]
    Internal(String),
}

impl From<crate::service::db::DbError> for ApiError {
    /// A busy store (lock or statement timeout, pool exhausted, SQLite's write lock held by
    /// another process) is a 503 with `Retry-After`; anything else is an internal error.
    fn from(e: crate::service::db::DbError) -> Self {
        if e.is_busy() {
            tracing::warn!(error = %e, "database busy");
            ApiError::Busy("the database is busy".into())
        } else {
            ApiError::Internal(e.to_string())
        }
    }
}

/// Seconds a client is asked to wait before retrying a 503.
pub const RETRY_AFTER_S: u64 = 2;

impl ApiError {
    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::Validation(_) | ApiError::Job { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::MalformedJson { .. } | ApiError::BadRequest(_) => StatusCode::BAD_REQUEST,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::IdempotencyConflict(_) | ApiError::AlreadyFinished(..) => {
                StatusCode::CONFLICT
            }
            ApiError::PayloadTooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Unavailable | ApiError::Busy(_) | ApiError::Timeout(_) => {
                StatusCode::SERVICE_UNAVAILABLE
            }
            ApiError::BodyTimeout(_) => StatusCode::REQUEST_TIMEOUT,
            ApiError::NotAcceptable(..) => StatusCode::NOT_ACCEPTABLE,
            ApiError::UriTooLong(_) => StatusCode::URI_TOO_LONG,
            ApiError::Unauthorized(_) => StatusCode::UNAUTHORIZED,
            ApiError::Forbidden(_) => StatusCode::FORBIDDEN,
            ApiError::TooManyRequests { .. } => StatusCode::TOO_MANY_REQUESTS,
            ApiError::NotFinished(..) => StatusCode::CONFLICT,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// The stable machine-readable code.
    pub fn code(&self) -> &str {
        match self {
            ApiError::Validation(_) => "validation-failed",
            ApiError::MalformedJson { .. } => "malformed-json",
            ApiError::BadRequest(_) => "invalid-request",
            ApiError::NotFound(_) => "not-found",
            ApiError::IdempotencyConflict(_) => "idempotency-key-reused",
            ApiError::AlreadyFinished(..) => "job-already-finished",
            ApiError::PayloadTooLarge(_) => "payload-too-large",
            ApiError::UnsupportedMediaType(_) => "unsupported-media-type",
            ApiError::MethodNotAllowed => "method-not-allowed",
            ApiError::Job { code, .. } => code,
            ApiError::Unavailable => "database-unavailable",
            ApiError::Busy(_) => "service-busy",
            ApiError::Timeout(_) => "request-timeout",
            ApiError::BodyTimeout(_) => "body-timeout",
            ApiError::NotAcceptable(..) => "not-acceptable",
            ApiError::UriTooLong(_) => "uri-too-long",
            ApiError::Unauthorized(_) => "unauthorized",
            ApiError::Forbidden(_) => "forbidden",
            ApiError::TooManyRequests { .. } => "too-many-requests",
            ApiError::NotFinished(..) => "job-not-finished",
            ApiError::Internal(_) => "internal-error",
        }
    }

    fn title(&self) -> &'static str {
        match self {
            ApiError::Validation(_) => "The document is invalid",
            ApiError::MalformedJson { .. } => "The body is not valid JSON",
            ApiError::BadRequest(_) => "Bad request",
            ApiError::NotFound(_) => "Not found",
            ApiError::IdempotencyConflict(_) => "Idempotency key reused",
            ApiError::AlreadyFinished(..) => "Job already finished",
            ApiError::PayloadTooLarge(_) => "Payload too large",
            ApiError::UnsupportedMediaType(_) => "Unsupported media type",
            ApiError::MethodNotAllowed => "Method not allowed",
            ApiError::Job { .. } => "The computation failed",
            ApiError::Unavailable => "Service unavailable",
            ApiError::Busy(_) => "Service busy",
            ApiError::Timeout(_) => "Request timed out",
            ApiError::BodyTimeout(_) => "Request body timed out",
            ApiError::NotAcceptable(..) => "Not acceptable",
            ApiError::UriTooLong(_) => "URI too long",
            ApiError::Unauthorized(_) => "Unauthorized",
            ApiError::Forbidden(_) => "Forbidden",
            ApiError::TooManyRequests { .. } => "Too many requests",
            ApiError::NotFinished(..) => "Job not finished",
            ApiError::Internal(_) => "Internal server error",
        }
    }

    /// The problem document (RFC 9457 §3) with `code` and, for validation, `errors`.
    pub fn problem(&self) -> Value {
        let detail = match self {
            ApiError::Internal(_) => "an internal error occurred; it has been logged".to_string(),
            ApiError::Validation(v) => v.to_string(),
            other => other.to_string(),
        };
        let mut body = json!({
            "type": format!("https://rotoropt.invalid/problems/{}", self.code()),
            "title": self.title(),
            "status": self.status().as_u16(),
            "detail": detail,
            "code": self.code(),
        });
        match self {
            ApiError::Validation(v) => body["errors"] = json!(v.errors),
            ApiError::MalformedJson { line, column, .. } => {
                body["errors"] = json!([FieldError {
                    path: String::new(),
                    message: format!("malformed JSON at line {line}, column {column}"),
                }]);
                body["line"] = json!(line);
                body["column"] = json!(column);
            }
            ApiError::Job { details, .. } => body["details"] = details.clone(),
            _ => {}
        }
        body
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        if let ApiError::Internal(msg) = &self {
            tracing::error!(error = %msg, "internal error");
        }
        let status = self.status();
        let mut resp = (
            status,
            [(header::CONTENT_TYPE, "application/problem+json")],
            self.problem().to_string(),
        )
            .into_response();
        if status == StatusCode::SERVICE_UNAVAILABLE {
            resp.headers_mut().insert(
                header::RETRY_AFTER,
                header::HeaderValue::from(RETRY_AFTER_S),
            );
        }
        if let ApiError::TooManyRequests { retry_after_s, .. } = &self {
            resp.headers_mut().insert(
                header::RETRY_AFTER,
                header::HeaderValue::from(*retry_after_s),
            );
        }
        if status == StatusCode::UNAUTHORIZED {
            resp.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                header::HeaderValue::from_static("Bearer realm=\"rotoropt\""),
            );
        }
        resp
    }
}

/// Parse a JSON body, naming the position of a syntax error.
pub fn parse_json(body: &[u8]) -> Result<Value, ApiError> {
    serde_json::from_slice(body).map_err(|e| ApiError::MalformedJson {
        message: e.to_string(),
        line: e.line(),
        column: e.column(),
    })
}

/// Map a body-reading rejection (size limit, read timeout) to a problem.
pub fn body_rejection(
    rej: axum::extract::rejection::BytesRejection,
    limit: usize,
    timeout: std::time::Duration,
) -> ApiError {
    if rej.status() == StatusCode::PAYLOAD_TOO_LARGE {
        return ApiError::PayloadTooLarge(limit);
    }
    // The body-timeout layer's error is somewhere in the rejection's source chain.
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(&rej);
    while let Some(e) = source {
        if e.is::<tower_http::timeout::TimeoutError>() {
            return ApiError::BodyTimeout(timeout.as_secs().max(1));
        }
        source = e.source();
    }
    ApiError::BadRequest(rej.body_text())
}

/// The request's body must be JSON: `application/json` or an `application/*+json` type, with
/// any parameters. A missing Content-Type is refused too (415).
pub fn require_json(headers: &axum::http::HeaderMap) -> Result<(), ApiError> {
    let Some(ct) = headers.get(header::CONTENT_TYPE) else {
        return Err(ApiError::UnsupportedMediaType(
            "none (send Content-Type: application/json)".into(),
        ));
    };
    let text = ct.to_str().unwrap_or_default();
    let essence = text
        .split(';')
        .next()
        .unwrap_or_default()
        .trim()
        .to_ascii_lowercase();
    let json = essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"));
    if json {
        Ok(())
    } else {
        Err(ApiError::UnsupportedMediaType(
            text.chars().take(100).collect(),
        ))
    }
}
