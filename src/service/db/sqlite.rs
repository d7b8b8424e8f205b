//! SQLite back end: the embedded default (`rotoropt serve` needs nothing else).
//!
//! WAL journal (readers never block the writer), a busy timeout (writers queue instead of
//! failing), and every write transaction opened with `BEGIN IMMEDIATE` so it takes the write
//! lock up front; a deferred transaction that reads then writes could fail with `SQLITE_BUSY`
//! without waiting. The claim is one `UPDATE … RETURNING` inside such a transaction, so two
//! workers (threads or processes sharing the file) can never claim the same job.

use super::common::{job_columns, job_summary_columns, key_columns, row_helpers, store_methods};
use super::{
    now_ms, state_event, AuditRow, CancelOutcome, Claimed, DbError, DbSettings, DeleteOutcome,
    DeliveryRow, EventRow, Inserted, IterationRow, JobFilter, JobRow, JobState, KeyRow, NewJob,
    TenantRow, WebhookDue, WebhookOutcome,
};
use serde_json::Value;
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteRow, SqliteSynchronous,
};
use sqlx::{Row, Sqlite, SqlitePool, Transaction};
use std::str::FromStr;

#[derive(Debug, Clone)]
pub struct SqliteStore {
    pool: SqlitePool,
}

const CLAIM: &str = "UPDATE jobs SET state = 'running', lease_token = $1, lease_expires_at = $2, \
     worker_id = $3, attempts = attempts + 1, cancel_requested = 0, \
     started_at = COALESCE(started_at, $4), updated_at = $4 \
     WHERE id = (SELECT j.id FROM jobs j WHERE j.state IN ('queued', 'retrying') AND j.run_after <= $4 \
                 AND ($5 <= 0 OR j.tenant IS NULL OR (SELECT COUNT(*) FROM jobs r \
                      WHERE r.tenant = j.tenant AND r.state = 'running') < $5) \
                 ORDER BY j.id LIMIT 1) \
     RETURNING id, kind, spec, attempts";

/// The next webhook due: a terminal job whose notification is pending and not leased.
const WEBHOOK_CLAIM: &str = "UPDATE jobs SET webhook_attempts = webhook_attempts + 1, \
     webhook_next_at = $2 \
     WHERE id = (SELECT id FROM jobs WHERE webhook_state = 'pending' \
                 AND state IN ('succeeded', 'failed', 'cancelled') \
                 AND (webhook_next_at IS NULL OR webhook_next_at <= $1) ORDER BY id LIMIT 1) \
     RETURNING id, notify_url, tenant, webhook_attempts";

impl SqliteStore {
    /// A writer waits at most `busy_timeout` for the write lock (held by another process,
    /// possibly a stopped one: SQLite cannot take a lock back), then fails as busy, which the
    /// API answers with 503 and `Retry-After`.
    pub async fn connect(url: &str, settings: &DbSettings) -> Result<Self, DbError> {
        let opts = SqliteConnectOptions::from_str(url)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(settings.busy_timeout)
            .foreign_keys(true);
        let pool = SqlitePoolOptions::new()
            .max_connections(settings.max_connections.min(8))
            .acquire_timeout(settings.acquire_timeout)
            .connect_with(opts)
            .await?;
        Ok(Self { pool })
    }

    pub async fn migrate(&self) -> Result<(), DbError> {
        super::common::migrator(&[
            (
                "init",
                include_str!("../../../migrations/sqlite/0001_init.sql"),
            ),
            (
                "tenants",
                include_str!("../../../migrations/sqlite/0002_tenants.sql"),
            ),
        ])
        .run(&self.pool)
        .await?;
        Ok(())
    }

    async fn begin_write(&self) -> Result<Transaction<'static, Sqlite>, DbError> {
        Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?)
    }

    store_methods!(CLAIM, WEBHOOK_CLAIM);
}

row_helpers!(Sqlite, SqliteRow);

/// SQLite's write transactions are exclusive (`BEGIN IMMEDIATE`): nothing more to lock.
async fn lock_tenant(_tx: &mut Transaction<'static, Sqlite>, _tenant: &str) -> Result<(), DbError> {
    Ok(())
}
