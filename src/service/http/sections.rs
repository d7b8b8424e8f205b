//! `POST /v1/sections/evaluate`: a `section` job run inline (small body limit, one evaluation
//! per core at a time), answered with the same result JSON the job would store.

use super::error::{body_rejection, parse_json, require_json, ApiError};
use super::AppState;
use crate::job::{JobError, NullObserver};
use crate::spec::ValidationErrors;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, State};
use axum::http::HeaderMap;
use axum::routing::post;
use axum::{Json, Router};
use serde_json::Value;
use std::panic::AssertUnwindSafe;

pub fn router(state: AppState) -> Router {
    let limit = state.config.max_section_body_bytes;
    Router::new()
        .route("/v1/sections/evaluate", post(evaluate))
        .layer(DefaultBodyLimit::max(limit))
        .with_state(state)
}

async fn evaluate(
    State(st): State<AppState>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<Value>, ApiError> {
    require_json(&headers)?;
    let body = body.map_err(|r| {
        body_rejection(
            r,
            st.config.max_section_body_bytes,
            st.config.body_read_timeout,
        )
    })?;
    let mut doc = parse_json(&body)?;
    match doc.as_object_mut() {
        None => {
            return Err(ApiError::Validation(ValidationErrors::single(
                "",
                "expected a JSON object (a section job document)",
            )))
        }
        Some(m) => match m.get("kind") {
            None => {
                m.insert("kind".into(), Value::String("section".into()));
            }
            Some(Value::String(k)) if k == "section" => {}
            Some(_) => {
                return Err(ApiError::Validation(ValidationErrors::single(
                    "/kind",
                    "this endpoint evaluates `section` jobs only",
                )))
            }
        },
    }
    // Everything after the parse (validation included) runs on the blocking pool.
    let _slot = st
        .inline_slots
        .clone()
        .acquire_owned()
        .await
        .map_err(|e| ApiError::Internal(e.to_string()))?;
    let runner = st.runner.clone();
    let out = tokio::task::spawn_blocking(move || {
        std::panic::catch_unwind(AssertUnwindSafe(|| {
            runner
                .validate(&doc)
                .map_err(JobError::Invalid)
                .and_then(|v| match v.kind.as_str() {
                    "section" => runner.run(&doc, None, &mut NullObserver),
                    _ => Err(JobError::Invalid(ValidationErrors::single(
                        "/kind",
                        "this endpoint evaluates `section` jobs only",
                    ))),
                })
        }))
    })
    .await
    .map_err(|e| ApiError::Internal(e.to_string()))?;
    match out {
        Ok(Ok(v)) => Ok(Json(v)),
        Ok(Err(JobError::Invalid(v))) => Err(ApiError::Validation(v)),
        Ok(Err(e)) => Err(ApiError::Job {
            code: e.code().to_string(),
            message: e.to_string(),
            details: e.to_json()["details"].clone(),
        }),
        Err(_) => Err(ApiError::Internal("section evaluation panicked".into())),
    }
}
