//! Who may call what: authentication by API key (`Authorization: Bearer rk_…`), the per-key
//! rate limit, and the caller handed to the handlers (docs/service.md, "Security model").
//!
//! Open without a key: `/healthz`, `/readyz`, `/openapi.json`. `/metrics` needs an admin key
//! when authentication is on. Everything else needs a valid, unrevoked key when authentication
//! applies: always with `--auth required`, never with `--auth off`, and with `--auth auto` (the
//! default) when the bind address is not loopback or any key exists.

use super::error::ApiError;
use super::AppState;
use crate::service::auth::{self, AuthMode, Principal, Role};
use axum::extract::{Request, State};
use axum::http::header;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The caller of a request: a key's principal, or nobody when authentication is off.
#[derive(Debug, Clone, Default)]
pub struct Caller(pub Option<Principal>);

impl Caller {
    /// The tenant the caller acts for (None: authentication off).
    pub fn tenant(&self) -> Option<&str> {
        self.0.as_ref().map(|p| p.tenant.as_str())
    }
    pub fn key_id(&self) -> Option<&str> {
        self.0.as_ref().map(|p| p.key_id.as_str())
    }
    /// Admins, and everybody when authentication is off, see every tenant.
    pub fn sees_all(&self) -> bool {
        self.0.as_ref().is_none_or(Principal::is_admin)
    }
    /// May the caller see a job of `tenant`? Another tenant's job answers 404, as if it did
    /// not exist.
    pub fn may_see(&self, tenant: Option<&str>) -> bool {
        self.sees_all() || tenant == self.tenant()
    }
}

/// Whether authentication applies now, with the "any key exists" answer cached for 2 s.
#[derive(Debug, Default)]
pub struct AuthPolicy {
    pub mode: AuthMode,
    pub loopback: bool,
    keys_exist: AtomicBool,
    checked_at_ms: AtomicI64,
}

impl AuthPolicy {
    pub fn new(mode: AuthMode, loopback: bool) -> Self {
        Self {
            mode,
            loopback,
            keys_exist: AtomicBool::new(false),
            checked_at_ms: AtomicI64::new(i64::MIN / 2),
        }
    }

    async fn required(&self, st: &AppState) -> Result<bool, ApiError> {
        match self.mode {
            AuthMode::Off => Ok(false),
            AuthMode::Required => Ok(true),
            AuthMode::Auto if !self.loopback => Ok(true),
            AuthMode::Auto => {
                let now = crate::service::db::now_ms();
                if now - self.checked_at_ms.load(Ordering::Relaxed) > 2_000 {
                    let n = st.store.active_keys().await?;
                    self.keys_exist.store(n > 0, Ordering::Relaxed);
                    self.checked_at_ms.store(now, Ordering::Relaxed);
                }
                Ok(self.keys_exist.load(Ordering::Relaxed))
            }
        }
    }
}

/// Token buckets per key (in this process: with several API processes each enforces it).
#[derive(Debug, Default)]
pub struct RateLimiter {
    buckets: Mutex<HashMap<String, (f64, Instant)>>,
}

impl RateLimiter {
    /// Take one token for `key`; `Err(seconds to wait)` when the bucket is empty.
    fn take(&self, key: &str, rate: f64, burst: f64) -> Result<(), u64> {
        if rate <= 0.0 {
            return Ok(());
        }
        let now = Instant::now();
        let Ok(mut map) = self.buckets.lock() else {
            return Ok(());
        };
        if map.len() > 100_000 {
            map.clear();
        }
        let (tokens, last) = map.entry(key.to_string()).or_insert((burst, now));
        *tokens = (*tokens + now.duration_since(*last).as_secs_f64() * rate).min(burst);
        *last = now;
        if *tokens >= 1.0 {
            *tokens -= 1.0;
            Ok(())
        } else {
            Err(((1.0 - *tokens) / rate).ceil().max(1.0) as u64)
        }
    }
}

fn open_route(path: &str) -> bool {
    matches!(path, "/healthz" | "/readyz" | "/openapi.json")
}

/// Authenticate the request and put its [`Caller`] in the extensions.
pub async fn authenticate(State(st): State<AppState>, mut req: Request, next: Next) -> Response {
    // Only owned parts cross the awaits (a request body is not `Sync`).
    let path = req.uri().path().to_string();
    let authorization = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    match caller_of(&st, &path, authorization.as_deref()).await {
        Ok(caller) => {
            req.extensions_mut().insert(caller);
            next.run(req).await
        }
        Err(e) => e.into_response(),
    }
}

async fn caller_of(
    st: &AppState,
    path: &str,
    authorization: Option<&str>,
) -> Result<Caller, ApiError> {
    if open_route(path) || !st.auth.required(st).await? {
        return Ok(Caller(None));
    }
    let token = authorization
        .and_then(|v| {
            v.strip_prefix("Bearer ")
                .or_else(|| v.strip_prefix("bearer "))
        })
        .map(str::trim)
        .ok_or(ApiError::Unauthorized(
            "an API key is required (Authorization: Bearer …)",
        ))?;
    let (id, secret) =
        auth::parse_token(token).ok_or(ApiError::Unauthorized("the API key is malformed"))?;
    let row = st
        .store
        .find_key(id)
        .await?
        .filter(|r| r.revoked_at.is_none() && auth::verify(r, secret))
        .ok_or(ApiError::Unauthorized("the API key is invalid or revoked"))?;
    let role = Role::parse(&row.role).unwrap_or(Role::Member);
    if let Err(wait) = st.limiter.take(
        &row.id,
        st.config.rate_limit_per_s,
        st.config.rate_limit_burst,
    ) {
        return Err(ApiError::TooManyRequests {
            message: format!(
                "more than {} requests per second with this key",
                st.config.rate_limit_per_s
            ),
            retry_after_s: wait,
        });
    }
    if path == "/metrics" && role != Role::Admin {
        return Err(ApiError::Forbidden("the metrics need an admin key".into()));
    }
    if let Err(e) = st.store.touch_key(&row.id).await {
        tracing::debug!(error = %e, "could not record the key's last use");
    }
    Ok(Caller(Some(Principal {
        key_id: row.id,
        tenant: row.tenant,
        role,
    })))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bucket_refills_at_its_rate() {
        let l = RateLimiter::default();
        for _ in 0..3 {
            assert!(l.take("k", 1.0, 3.0).is_ok());
        }
        assert_eq!(l.take("k", 1.0, 3.0), Err(1));
        assert!(l.take("other", 1.0, 3.0).is_ok(), "buckets are per key");
        assert!(l.take("k", 0.0, 1.0).is_ok(), "rate 0 = no limit");
    }
}
