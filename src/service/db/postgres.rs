//! PostgreSQL back end: the scale-out path, any number of `serve`/`worker` processes on one
//! database. The claim selects the oldest runnable job with `FOR UPDATE SKIP LOCKED` inside the
//! same `UPDATE … RETURNING`, so concurrent claimers skip each other's rows instead of blocking
//! or double-claiming.

use super::common::{job_columns, row_helpers, store_methods};
use super::{
    now_ms, state_event, CancelOutcome, Claimed, DbError, EventRow, Inserted, IterationRow,
    JobFilter, JobRow, JobState, NewJob,
};
use serde_json::Value;
use sqlx::postgres::{PgPoolOptions, PgRow};
use sqlx::{PgPool, Postgres, Row, Transaction};
use std::time::Duration;

#[derive(Debug, Clone)]
pub struct PgStore {
    pool: PgPool,
}

const CLAIM: &str = "UPDATE jobs SET state = 'running', lease_token = $1, lease_expires_at = $2, \
     worker_id = $3, attempts = attempts + 1, cancel_requested = FALSE, \
     started_at = COALESCE(started_at, $4), updated_at = $4 \
     WHERE id = (SELECT id FROM jobs WHERE state IN ('queued', 'retrying') AND run_after <= $4 \
                 ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED) \
     RETURNING id, kind, spec, attempts";

impl PgStore {
    pub async fn connect(url: &str) -> Result<Self, DbError> {
        let pool = PgPoolOptions::new()
            .max_connections(10)
            .acquire_timeout(Duration::from_secs(10))
            .connect(url)
            .await?;
        Ok(Self { pool })
    }

    pub async fn migrate(&self) -> Result<(), DbError> {
        super::common::migrator(include_str!("../../../migrations/postgres/0001_init.sql"))
            .run(&self.pool)
            .await?;
        Ok(())
    }

    async fn begin_write(&self) -> Result<Transaction<'static, Postgres>, DbError> {
        Ok(self.pool.begin().await?)
    }

    store_methods!(CLAIM);
}

row_helpers!(Postgres, PgRow);
