//! Job storage (DESIGN.md §3.6): one [`Store`] with two implementations, SQLite (embedded
//! default: WAL, busy timeout, short `BEGIN IMMEDIATE` write transactions) and PostgreSQL (the
//! scale-out path: `FOR UPDATE SKIP LOCKED` claims). All SQL of the service lives under this
//! module.
//!
//! Schema (`migrations/{sqlite,postgres}/0001_init.sql`): `jobs` (one row per job, with its
//! lease), `job_iterations` (append-only, keyed by `(job_id, iteration)`, each row carrying the
//! resume state written in the same transaction) and `job_events` (the log that SSE replays;
//! its `seq` is the event id).
//!
//! Fencing: every write a worker makes names its lease token and requires `state = 'running'`,
//! so a worker whose lease expired (and whose job another worker now holds) cannot write, and a
//! finished job never changes.
//!
//! Times are Unix milliseconds. JSON is stored as text produced by serde_json.

mod common;
pub mod postgres;
pub mod sqlite;

use serde_json::Value;

pub use crate::service::config::DbSettings;
pub use postgres::PgStore;
pub use sqlite::SqliteStore;

/// Why a storage call failed.
#[derive(Debug, thiserror::Error)]
pub enum DbError {
    #[error("database error: {0}")]
    Sqlx(#[from] sqlx::Error),
    #[error("migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("unsupported database URL `{0}` (expected sqlite:… or postgres://…)")]
    UnsupportedUrl(String),
    #[error("stored JSON is corrupt: {0}")]
    Corrupt(#[from] serde_json::Error),
}

impl DbError {
    /// The store is busy or a lock is held elsewhere (pool exhausted, SQLite's write lock taken,
    /// a PostgreSQL lock or statement timeout): the request may succeed if retried, so the API
    /// answers 503 with `Retry-After`, never 500.
    pub fn is_busy(&self) -> bool {
        let DbError::Sqlx(e) = self else {
            return false;
        };
        match e {
            sqlx::Error::PoolTimedOut | sqlx::Error::PoolClosed => true,
            sqlx::Error::Io(_) => true,
            sqlx::Error::Database(d) => {
                let code = d.code();
                let code = code.as_deref().unwrap_or_default();
                // PostgreSQL: lock_not_available, query_canceled (statement/lock timeout),
                // idle_in_transaction_session_timeout, serialization/deadlock, too many
                // connections, admin shutdown. SQLite: SQLITE_BUSY (5) and SQLITE_LOCKED (6),
                // with their extended codes (the low byte).
                matches!(
                    code,
                    "55P03" | "57014" | "25P03" | "40001" | "40P01" | "53300" | "57P01"
                ) || code.parse::<i64>().is_ok_and(|c| matches!(c & 0xff, 5 | 6))
            }
            _ => false,
        }
    }
}

/// The job states (DESIGN.md §3.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    Queued,
    Running,
    Retrying,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobState {
    pub const ALL: [JobState; 6] = [
        JobState::Queued,
        JobState::Running,
        JobState::Retrying,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Retrying => "retrying",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }
    pub fn parse(s: &str) -> Option<JobState> {
        JobState::ALL.into_iter().find(|st| st.as_str() == s)
    }
    /// Terminal states never change again.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }
}

/// A job as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRow {
    pub id: String,
    pub kind: String,
    pub state: JobState,
    pub spec: Value,
    pub idempotency_key: Option<String>,
    pub progress: f64,
    pub progress_message: Option<String>,
    pub result: Option<Value>,
    pub error: Option<Value>,
    pub attempts: i64,
    pub max_attempts: i64,
    pub cancel_requested: bool,
    pub worker_id: Option<String>,
    pub created_at: i64,
    pub started_at: Option<i64>,
    pub finished_at: Option<i64>,
    pub updated_at: i64,
    /// The tenant that submitted it (None when authentication is off).
    pub tenant: Option<String>,
    /// The id of the key that submitted it.
    pub key_id: Option<String>,
    /// Where to POST the summary when it ends.
    pub notify_url: Option<String>,
    /// `pending`, `delivered` or `failed` (None: no webhook).
    pub webhook_state: Option<String>,
}

/// A job to insert.
#[derive(Debug, Clone, Default)]
pub struct NewJob {
    pub id: String,
    pub kind: String,
    pub spec: Value,
    /// Stored scoped by tenant (`tenant/key`), so keys are per tenant.
    pub idempotency_key: Option<String>,
    pub max_attempts: i64,
    pub tenant: Option<String>,
    pub key_id: Option<String>,
    pub notify_url: Option<String>,
    /// Refuse the insert when the tenant already has this many queued or retrying jobs.
    pub max_queued: Option<i64>,
}

/// A tenant as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct TenantRow {
    pub name: String,
    pub webhook_secret: String,
    pub max_job_cpu_seconds: Option<f64>,
}

/// An API key as stored: its public id and a salted hash of its secret, never the key.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyRow {
    pub id: String,
    pub tenant: String,
    /// `member` or `admin`.
    pub role: String,
    pub salt: String,
    pub hash: String,
    pub created_at: i64,
    pub last_used_at: Option<i64>,
    pub revoked_at: Option<i64>,
}

/// One audit entry of a job.
#[derive(Debug, Clone, PartialEq)]
pub struct AuditRow {
    pub tenant: Option<String>,
    pub key_id: Option<String>,
    pub action: String,
    pub at: i64,
}

/// What [`Store::delete_job`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum DeleteOutcome {
    NotFound,
    NotTerminal(JobState),
    Deleted,
}

/// A webhook delivery that is due.
#[derive(Debug, Clone, PartialEq)]
pub struct WebhookDue {
    pub job_id: String,
    pub url: String,
    pub tenant: Option<String>,
    /// This attempt's number (from 1).
    pub attempt: i64,
}

/// The outcome of one delivery attempt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WebhookOutcome {
    Delivered,
    RetryAfterMs(i64),
    GaveUp,
}

/// One recorded delivery attempt.
#[derive(Debug, Clone, PartialEq)]
pub struct DeliveryRow {
    pub attempt: i64,
    pub url: String,
    pub status_code: Option<i64>,
    pub error: Option<String>,
    pub at: i64,
}

/// What [`Store::insert_job`] did.
#[derive(Debug, Clone)]
pub enum Inserted {
    /// A new job.
    Created(JobRow),
    /// A job with the same idempotency key already existed (its spec may differ: the caller
    /// compares).
    Existing(JobRow),
    /// The tenant's queue is full.
    QuotaExceeded { queued: i64, limit: i64 },
}

/// One stored iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationRow {
    pub iteration: i64,
    pub record: Value,
    pub worker_id: String,
    pub attempt: i64,
    pub created_at: i64,
}

/// One SSE event.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRow {
    pub seq: i64,
    pub event: String,
    pub data: String,
}

/// A job a worker has just claimed, with its lease.
#[derive(Debug, Clone)]
pub struct Claimed {
    pub id: String,
    pub kind: String,
    pub spec: Value,
    pub attempt: i64,
    pub lease_token: String,
}

/// Filters and cursor for listing jobs (newest first).
#[derive(Debug, Clone, Default)]
pub struct JobFilter {
    pub state: Option<JobState>,
    pub kind: Option<String>,
    /// Only jobs whose id sorts before this one (the previous page's last id).
    pub before: Option<String>,
    pub limit: i64,
    /// Only this tenant's jobs.
    pub tenant: Option<String>,
}

/// What the outcome of a request to cancel was.
#[derive(Debug, Clone)]
pub enum CancelOutcome {
    NotFound,
    /// Queued/retrying jobs are cancelled at once; running ones get `cancel_requested`.
    Accepted(JobRow),
    /// Already succeeded or failed: nothing to cancel.
    Finished(JobRow),
}

/// The storage back end, chosen from the database URL.
#[derive(Debug, Clone)]
pub enum Store {
    Sqlite(SqliteStore),
    Postgres(PgStore),
}

macro_rules! dispatch {
    ($self:ident, $s:ident => $e:expr) => {
        match $self {
            Store::Sqlite($s) => $e,
            Store::Postgres($s) => $e,
        }
    };
}

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> i64 {
    chrono::Utc::now().timestamp_millis()
}

impl Store {
    /// Connect to `url` (`sqlite:PATH`/`sqlite://PATH`, created if missing, or `postgres://…`)
    /// with the default timeouts.
    pub async fn connect(url: &str) -> Result<Store, DbError> {
        Self::connect_with(url, &DbSettings::default()).await
    }

    /// Connect to `url` with the given session timeouts.
    pub async fn connect_with(url: &str, settings: &DbSettings) -> Result<Store, DbError> {
        if url.starts_with("sqlite:") {
            Ok(Store::Sqlite(SqliteStore::connect(url, settings).await?))
        } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Ok(Store::Postgres(PgStore::connect(url, settings).await?))
        } else {
            Err(DbError::UnsupportedUrl(url.to_string()))
        }
    }

    pub fn backend(&self) -> &'static str {
        match self {
            Store::Sqlite(_) => "sqlite",
            Store::Postgres(_) => "postgres",
        }
    }

    /// Apply the embedded migrations for this back end.
    pub async fn migrate(&self) -> Result<(), DbError> {
        dispatch!(self, s => s.migrate().await)
    }

    /// `SELECT 1`: is the database reachable?
    pub async fn ping(&self) -> Result<(), DbError> {
        dispatch!(self, s => s.ping().await)
    }

    pub async fn close(&self) {
        dispatch!(self, s => s.close().await)
    }

    /// Insert a queued job, or return the existing job with the same idempotency key.
    pub async fn insert_job(&self, job: &NewJob) -> Result<Inserted, DbError> {
        dispatch!(self, s => s.insert_job(job).await)
    }

    pub async fn get_job(&self, id: &str) -> Result<Option<JobRow>, DbError> {
        dispatch!(self, s => s.get_job(id).await)
    }

    /// The state of one job (a light read: no documents).
    pub async fn job_state(&self, id: &str) -> Result<Option<JobState>, DbError> {
        dispatch!(self, s => s.job_state(id).await)
    }

    /// A read-only look at a running job's cancel flag. `None` = the lease is no longer ours.
    pub async fn cancel_requested(&self, id: &str, token: &str) -> Result<Option<bool>, DbError> {
        dispatch!(self, s => s.cancel_requested(id, token).await)
    }

    pub async fn list_jobs(&self, filter: &JobFilter) -> Result<Vec<JobRow>, DbError> {
        dispatch!(self, s => s.list_jobs(filter).await)
    }

    /// Iterations with number > `after` (all when `None`), ascending, at most `limit`.
    pub async fn list_iterations(
        &self,
        job_id: &str,
        after: Option<i64>,
        limit: i64,
    ) -> Result<Vec<IterationRow>, DbError> {
        dispatch!(self, s => s.list_iterations(job_id, after, limit).await)
    }

    /// The last stored iteration and its resume state.
    pub async fn last_iteration(&self, job_id: &str) -> Result<Option<(i64, Value)>, DbError> {
        dispatch!(self, s => s.last_iteration(job_id).await)
    }

    /// Events of `job_id` with seq > `after`, ascending.
    pub async fn events_after(
        &self,
        job_id: &str,
        after: i64,
        limit: i64,
    ) -> Result<Vec<EventRow>, DbError> {
        dispatch!(self, s => s.events_after(job_id, after, limit).await)
    }

    pub async fn request_cancel(&self, id: &str) -> Result<CancelOutcome, DbError> {
        dispatch!(self, s => s.request_cancel(id).await)
    }

    /// Claim the oldest runnable job (queued, or retrying past its back-off) for `worker_id`,
    /// skipping tenants that already run `max_running_per_tenant` jobs (0 = no limit).
    pub async fn claim(
        &self,
        worker_id: &str,
        lease_ms: i64,
        max_running_per_tenant: i64,
    ) -> Result<Option<Claimed>, DbError> {
        dispatch!(self, s => s.claim(worker_id, lease_ms, max_running_per_tenant).await)
    }

    /// Create the tenant with this webhook secret unless it exists; `true` if created.
    pub async fn ensure_tenant(&self, name: &str, secret: &str) -> Result<bool, DbError> {
        dispatch!(self, s => s.ensure_tenant(name, secret).await)
    }

    pub async fn tenant(&self, name: &str) -> Result<Option<TenantRow>, DbError> {
        dispatch!(self, s => s.tenant(name).await)
    }

    /// Set (or clear) a tenant's CPU budget for one job; `false` if no such tenant.
    pub async fn set_tenant_budget(
        &self,
        name: &str,
        seconds: Option<f64>,
    ) -> Result<bool, DbError> {
        dispatch!(self, s => s.set_tenant_budget(name, seconds).await)
    }

    pub async fn insert_key(&self, key: &KeyRow) -> Result<(), DbError> {
        dispatch!(self, s => s.insert_key(key).await)
    }

    pub async fn find_key(&self, id: &str) -> Result<Option<KeyRow>, DbError> {
        dispatch!(self, s => s.find_key(id).await)
    }

    pub async fn list_keys(&self) -> Result<Vec<KeyRow>, DbError> {
        dispatch!(self, s => s.list_keys().await)
    }

    /// Revoke a key; `false` if there is no such active key.
    pub async fn revoke_key(&self, id: &str) -> Result<bool, DbError> {
        dispatch!(self, s => s.revoke_key(id).await)
    }

    /// Record a key's use (at most once a minute).
    pub async fn touch_key(&self, id: &str) -> Result<(), DbError> {
        dispatch!(self, s => s.touch_key(id).await)
    }

    /// How many keys are not revoked.
    pub async fn active_keys(&self) -> Result<i64, DbError> {
        dispatch!(self, s => s.active_keys().await)
    }

    pub async fn record_audit(
        &self,
        job_id: &str,
        tenant: Option<&str>,
        key_id: Option<&str>,
        action: &str,
    ) -> Result<(), DbError> {
        dispatch!(self, s => s.record_audit(job_id, tenant, key_id, action).await)
    }

    pub async fn audit(&self, job_id: &str) -> Result<Vec<AuditRow>, DbError> {
        dispatch!(self, s => s.audit(job_id).await)
    }

    /// Delete a terminal job with its iterations, events and deliveries (its audit stays).
    pub async fn delete_job(&self, id: &str) -> Result<DeleteOutcome, DbError> {
        dispatch!(self, s => s.delete_job(id).await)
    }

    /// Lease the next due webhook for `lease_ms` (its attempt counter incremented).
    pub async fn claim_webhook(&self, lease_ms: i64) -> Result<Option<WebhookDue>, DbError> {
        dispatch!(self, s => s.claim_webhook(lease_ms).await)
    }

    pub async fn record_delivery(
        &self,
        job_id: &str,
        attempt: i64,
        url: &str,
        status_code: Option<i64>,
        error: Option<&str>,
        outcome: WebhookOutcome,
    ) -> Result<(), DbError> {
        dispatch!(self, s => s.record_delivery(job_id, attempt, url, status_code, error, outcome).await)
    }

    pub async fn deliveries(&self, job_id: &str) -> Result<Vec<DeliveryRow>, DbError> {
        dispatch!(self, s => s.deliveries(job_id).await)
    }

    /// Extend the lease. `None` = the lease is lost; `Some(cancel_requested)` otherwise.
    pub async fn heartbeat(
        &self,
        id: &str,
        token: &str,
        lease_ms: i64,
    ) -> Result<Option<bool>, DbError> {
        dispatch!(self, s => s.heartbeat(id, token, lease_ms).await)
    }

    /// Append one iteration with its resume state, fenced by the lease. `false` = lease lost.
    #[allow(clippy::too_many_arguments)]
    pub async fn append_iteration(
        &self,
        id: &str,
        token: &str,
        iteration: i64,
        record: &Value,
        resume_state: &Value,
        worker_id: &str,
        attempt: i64,
    ) -> Result<bool, DbError> {
        dispatch!(self, s => s.append_iteration(id, token, iteration, record, resume_state, worker_id, attempt).await)
    }

    /// Record progress, fenced by the lease.
    pub async fn set_progress(
        &self,
        id: &str,
        token: &str,
        fraction: f64,
        message: &str,
    ) -> Result<bool, DbError> {
        dispatch!(self, s => s.set_progress(id, token, fraction, message).await)
    }

    /// Move a running job to a terminal state, fenced by the lease.
    pub async fn finish(
        &self,
        id: &str,
        token: &str,
        state: JobState,
        result: Option<&Value>,
        error: Option<&Value>,
    ) -> Result<bool, DbError> {
        dispatch!(self, s => s.finish(id, token, state, result, error).await)
    }

    /// Give a running job back to the queue (`retrying`), fenced by the lease. With
    /// `refund_attempt` (graceful shutdown) the attempt does not count against the bound.
    pub async fn release(
        &self,
        id: &str,
        token: &str,
        refund_attempt: bool,
        error: Option<&Value>,
        backoff_ms: i64,
    ) -> Result<bool, DbError> {
        dispatch!(self, s => s.release(id, token, refund_attempt, error, backoff_ms).await)
    }

    /// Return jobs whose lease expired: `retrying` while attempts remain, `failed` after,
    /// `cancelled` if a cancel was pending. Returns the ids and new states.
    pub async fn sweep_expired(&self, backoff_ms: i64) -> Result<Vec<(String, JobState)>, DbError> {
        dispatch!(self, s => s.sweep_expired(backoff_ms).await)
    }

    /// Number of jobs per state (for `/metrics`).
    pub async fn count_by_state(&self) -> Result<Vec<(JobState, i64)>, DbError> {
        dispatch!(self, s => s.count_by_state().await)
    }
}

/// The data of a state-change event.
pub(crate) fn state_event(state: JobState) -> String {
    serde_json::json!({ "state": state.as_str() }).to_string()
}
