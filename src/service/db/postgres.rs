//! PostgreSQL back end: the scale-out path, any number of `serve`/`worker` processes on one
//! database. The claim selects the oldest runnable job with `FOR UPDATE SKIP LOCKED` inside the
//! same `UPDATE … RETURNING`, so concurrent claimers skip each other's rows instead of blocking
//! or double-claiming.

use super::common::{job_columns, job_summary_columns, key_columns, row_helpers, store_methods};
use super::{
    now_ms, state_event, AuditRow, CancelOutcome, Claimed, DbError, DbSettings, DeleteOutcome,
    DeliveryRow, EventRow, Inserted, IterationRow, JobFilter, JobRow, JobState, KeyRow, NewJob,
    TenantRow, WebhookDue, WebhookOutcome,
};
use serde_json::Value;
use sqlx::postgres::{PgConnectOptions, PgPoolOptions, PgRow};
use sqlx::{PgPool, Postgres, Row, Transaction};
use std::str::FromStr;
use std::time::Duration;

#[derive(Debug, Clone)]
pub struct PgStore {
    pool: PgPool,
}

const CLAIM: &str = "UPDATE jobs SET state = 'running', lease_token = $1, lease_expires_at = $2, \
     worker_id = $3, attempts = attempts + 1, cancel_requested = FALSE, \
     started_at = COALESCE(started_at, $4), updated_at = $4 \
     WHERE id = (SELECT j.id FROM jobs j WHERE j.state IN ('queued', 'retrying') AND j.run_after <= $4 \
                 AND ($5 <= 0 OR j.tenant IS NULL OR (SELECT COUNT(*) FROM jobs r \
                      WHERE r.tenant = j.tenant AND r.state = 'running') < $5) \
                 ORDER BY j.id LIMIT 1 FOR UPDATE SKIP LOCKED) \
     RETURNING id, kind, spec, attempts";

/// The next webhook due: a terminal job whose notification is pending and not leased.
const WEBHOOK_CLAIM: &str = "UPDATE jobs SET webhook_attempts = webhook_attempts + 1, \
     webhook_next_at = $2 \
     WHERE id = (SELECT id FROM jobs WHERE webhook_state = 'pending' \
                 AND state IN ('succeeded', 'failed', 'cancelled') \
                 AND (webhook_next_at IS NULL OR webhook_next_at <= $1) ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED) \
     RETURNING id, notify_url, tenant, webhook_attempts";

impl PgStore {
    /// Every session gets the timeouts of `settings`: a statement waits at most `lock_timeout`
    /// for a row lock and runs at most `statement_timeout`, and a session left idle inside a
    /// transaction (a worker process stopped mid-write) is ended by the server after
    /// `idle_in_transaction_timeout`, which releases its locks so that the sweeper and cancels
    /// can proceed.
    pub async fn connect(url: &str, settings: &DbSettings) -> Result<Self, DbError> {
        let ms = |d: Duration| d.as_millis().to_string();
        let opts = PgConnectOptions::from_str(url)?
            .application_name("rotoropt")
            .options([
                ("statement_timeout", ms(settings.statement_timeout)),
                ("lock_timeout", ms(settings.lock_timeout)),
                (
                    "idle_in_transaction_session_timeout",
                    ms(settings.idle_in_transaction_timeout),
                ),
            ]);
        let pool = PgPoolOptions::new()
            .max_connections(settings.max_connections)
            .acquire_timeout(settings.acquire_timeout)
            .connect_with(opts)
            .await?;
        Ok(Self { pool })
    }

    pub async fn migrate(&self) -> Result<(), DbError> {
        super::common::migrator(&[
            (
                "init",
                include_str!("../../../migrations/postgres/0001_init.sql"),
            ),
            (
                "tenants",
                include_str!("../../../migrations/postgres/0002_tenants.sql"),
            ),
        ])
        .run(&self.pool)
        .await?;
        Ok(())
    }

    async fn begin_write(&self) -> Result<Transaction<'static, Postgres>, DbError> {
        Ok(self.pool.begin().await?)
    }

    store_methods!(CLAIM, WEBHOOK_CLAIM);
}

row_helpers!(Postgres, PgRow);

/// Serializes one tenant's submissions for the quota count (a transaction-scoped advisory lock).
async fn lock_tenant(tx: &mut Transaction<'static, Postgres>, tenant: &str) -> Result<(), DbError> {
    sqlx::query("SELECT pg_advisory_xact_lock(hashtext($1))")
        .bind(tenant)
        .execute(&mut **tx)
        .await?;
    Ok(())
}
