//! The SQL both back ends share. SQLite and PostgreSQL both accept `$N` placeholders, and the
//! schemas use types that decode to the same Rust types (`i64`, `f64`, `bool`, `String`), so the
//! statements are written once here and instantiated per back end by [`store_methods!`]; only
//! the claim statement and how a write transaction begins differ (see `sqlite.rs`,
//! `postgres.rs`).

/// Generates the shared `impl` body. `$claim` is the back end's claim statement; the type must
/// provide `self.pool` and `async fn begin_write(&self)`.
macro_rules! store_methods {
    ($claim:expr, $webhook_claim:expr) => {
        pub async fn ping(&self) -> Result<(), DbError> {
            sqlx::query("SELECT 1").execute(&self.pool).await?;
            Ok(())
        }

        pub async fn close(&self) {
            self.pool.close().await;
        }

        pub async fn insert_job(&self, job: &NewJob) -> Result<Inserted, DbError> {
            if let Some(key) = &job.idempotency_key {
                if let Some(existing) = self.job_by_key(key).await? {
                    return Ok(Inserted::Existing(existing));
                }
            }
            let now = now_ms();
            let spec = serde_json::to_string(&job.spec)?;
            let mut tx = self.begin_write().await?;
            if let (Some(tenant), Some(limit)) = (&job.tenant, job.max_queued) {
                // Counted inside the write transaction (SQLite's is exclusive; PostgreSQL's takes
                // the tenant's advisory lock), so concurrent submissions cannot both slip in.
                lock_tenant(&mut tx, tenant).await?;
                let queued: i64 = sqlx::query_scalar(
                    "SELECT COUNT(*) FROM jobs WHERE tenant = $1 AND state IN ('queued', 'retrying')",
                )
                .bind(tenant)
                .fetch_one(&mut *tx)
                .await?;
                if queued >= limit {
                    tx.rollback().await?;
                    return Ok(Inserted::QuotaExceeded { queued, limit });
                }
            }
            let inserted = sqlx::query(
                "INSERT INTO jobs (id, kind, state, spec, idempotency_key, max_attempts, \
                 run_after, created_at, updated_at, tenant, key_id, notify_url, webhook_state) \
                 VALUES ($1, $2, 'queued', $3, $4, $5, $6, $6, $6, $7, $8, $9, $10)",
            )
            .bind(&job.id)
            .bind(&job.kind)
            .bind(&spec)
            .bind(&job.idempotency_key)
            .bind(job.max_attempts)
            .bind(now)
            .bind(&job.tenant)
            .bind(&job.key_id)
            .bind(&job.notify_url)
            .bind(job.notify_url.as_ref().map(|_| "pending"))
            .execute(&mut *tx)
            .await;
            match inserted {
                Ok(_) => {}
                Err(e) if is_unique_violation(&e) && job.idempotency_key.is_some() => {
                    // Another request with the same key won the race: report its job.
                    tx.rollback().await?;
                    let key = job.idempotency_key.as_deref().unwrap_or_default();
                    return match self.job_by_key(key).await? {
                        Some(existing) => Ok(Inserted::Existing(existing)),
                        None => Err(DbError::Sqlx(e)),
                    };
                }
                Err(e) => return Err(e.into()),
            }
            insert_event(&mut *tx, &job.id, "state", &state_event(JobState::Queued), now).await?;
            insert_audit(&mut *tx, &job.id, job.tenant.as_deref(), job.key_id.as_deref(), "submitted", now).await?;
            tx.commit().await?;
            let row = self
                .get_job(&job.id)
                .await?
                .ok_or(DbError::Sqlx(sqlx::Error::RowNotFound))?;
            Ok(Inserted::Created(row))
        }

        async fn job_by_key(&self, key: &str) -> Result<Option<JobRow>, DbError> {
            let row = sqlx::query(concat!(
                "SELECT ",
                job_columns!(),
                " FROM jobs WHERE idempotency_key = $1"
            ))
            .bind(key)
            .fetch_optional(&self.pool)
            .await?;
            row.map(|r| job_from_row(&r)).transpose()
        }

        pub async fn get_job(&self, id: &str) -> Result<Option<JobRow>, DbError> {
            let row = sqlx::query(concat!("SELECT ", job_columns!(), " FROM jobs WHERE id = $1"))
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
            row.map(|r| job_from_row(&r)).transpose()
        }

        pub async fn job_state(&self, id: &str) -> Result<Option<JobState>, DbError> {
            let row = sqlx::query("SELECT state FROM jobs WHERE id = $1")
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
            match row {
                None => Ok(None),
                Some(r) => {
                    let s: String = r.try_get("state")?;
                    Ok(JobState::parse(&s))
                }
            }
        }

        pub async fn cancel_requested(&self, id: &str, token: &str) -> Result<Option<bool>, DbError> {
            let row = sqlx::query(
                "SELECT cancel_requested FROM jobs WHERE id = $1 AND lease_token = $2 \
                 AND state = 'running'",
            )
            .bind(id)
            .bind(token)
            .fetch_optional(&self.pool)
            .await?;
            match row {
                None => Ok(None),
                Some(r) => Ok(Some(r.try_get::<bool, _>("cancel_requested")?)),
            }
        }

        pub async fn list_jobs(&self, f: &JobFilter) -> Result<Vec<JobRow>, DbError> {
            // NULL parameters switch a filter off, so one statement serves every combination.
            // A listing never reads the spec and result columns (a result can be megabytes).
            let rows = sqlx::query(concat!(
                "SELECT ",
                job_summary_columns!(),
                " FROM jobs WHERE ($1 IS NULL OR state = $1) AND ($2 IS NULL OR kind = $2) \
                 AND ($3 IS NULL OR id < $3) AND ($5 IS NULL OR tenant = $5) \
                 ORDER BY id DESC LIMIT $4"
            ))
            .bind(f.state.map(JobState::as_str))
            .bind(&f.kind)
            .bind(&f.before)
            .bind(f.limit)
            .bind(&f.tenant)
            .fetch_all(&self.pool)
            .await?;
            rows.iter().map(job_from_row).collect()
        }

        pub async fn list_iterations(
            &self,
            job_id: &str,
            after: Option<i64>,
            limit: i64,
        ) -> Result<Vec<IterationRow>, DbError> {
            let rows = sqlx::query(
                "SELECT iteration, record, worker_id, attempt, created_at FROM job_iterations \
                 WHERE job_id = $1 AND iteration > $2 ORDER BY iteration LIMIT $3",
            )
            .bind(job_id)
            .bind(after.unwrap_or(-1))
            .bind(limit)
            .fetch_all(&self.pool)
            .await?;
            rows.iter()
                .map(|r| {
                    Ok(IterationRow {
                        iteration: r.try_get("iteration")?,
                        record: serde_json::from_str(&r.try_get::<String, _>("record")?)?,
                        worker_id: r.try_get("worker_id")?,
                        attempt: r.try_get("attempt")?,
                        created_at: r.try_get("created_at")?,
                    })
                })
                .collect()
        }

        pub async fn last_iteration(&self, job_id: &str) -> Result<Option<(i64, Value)>, DbError> {
            let row = sqlx::query(
                "SELECT iteration, resume_state FROM job_iterations WHERE job_id = $1 \
                 ORDER BY iteration DESC LIMIT 1",
            )
            .bind(job_id)
            .fetch_optional(&self.pool)
            .await?;
            match row {
                None => Ok(None),
                Some(r) => Ok(Some((
                    r.try_get("iteration")?,
                    serde_json::from_str(&r.try_get::<String, _>("resume_state")?)?,
                ))),
            }
        }

        pub async fn events_after(
            &self,
            job_id: &str,
            after: i64,
            limit: i64,
        ) -> Result<Vec<EventRow>, DbError> {
            let rows = sqlx::query(
                "SELECT seq, event, data FROM job_events WHERE job_id = $1 AND seq > $2 \
                 ORDER BY seq LIMIT $3",
            )
            .bind(job_id)
            .bind(after)
            .bind(limit)
            .fetch_all(&self.pool)
            .await?;
            rows.iter()
                .map(|r| {
                    Ok(EventRow {
                        seq: r.try_get("seq")?,
                        event: r.try_get("event")?,
                        data: r.try_get("data")?,
                    })
                })
                .collect()
        }

        pub async fn request_cancel(&self, id: &str) -> Result<CancelOutcome, DbError> {
            let now = now_ms();
            let mut tx = self.begin_write().await?;
            // Not yet running: cancel at once. Running: flag it; the worker's heartbeat sees
            // the flag and the job stops at its next iteration.
            let direct = sqlx::query(
                "UPDATE jobs SET state = 'cancelled', finished_at = $2, updated_at = $2, \
                 lease_token = NULL, lease_expires_at = NULL \
                 WHERE id = $1 AND state IN ('queued', 'retrying')",
            )
            .bind(id)
            .bind(now)
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if direct == 1 {
                insert_event(&mut *tx, id, "state", &state_event(JobState::Cancelled), now).await?;
            } else {
                sqlx::query(
                    "UPDATE jobs SET cancel_requested = $2, updated_at = $3 \
                     WHERE id = $1 AND state = 'running'",
                )
                .bind(id)
                .bind(true)
                .bind(now)
                .execute(&mut *tx)
                .await?;
            }
            tx.commit().await?;
            Ok(match self.get_job(id).await? {
                None => CancelOutcome::NotFound,
                Some(j) if matches!(j.state, JobState::Succeeded | JobState::Failed) => {
                    CancelOutcome::Finished(j)
                }
                Some(j) => CancelOutcome::Accepted(j),
            })
        }

        pub async fn claim(
            &self,
            worker_id: &str,
            lease_ms: i64,
            max_running_per_tenant: i64,
        ) -> Result<Option<Claimed>, DbError> {
            let now = now_ms();
            let token = uuid::Uuid::new_v4().to_string();
            let mut tx = self.begin_write().await?;
            let row = sqlx::query($claim)
                .bind(&token)
                .bind(now + lease_ms)
                .bind(worker_id)
                .bind(now)
                .bind(max_running_per_tenant)
                .fetch_optional(&mut *tx)
                .await?;
            let Some(row) = row else {
                tx.commit().await?;
                return Ok(None);
            };
            let claimed = Claimed {
                id: row.try_get("id")?,
                kind: row.try_get("kind")?,
                spec: serde_json::from_str(&row.try_get::<String, _>("spec")?)?,
                attempt: row.try_get("attempts")?,
                lease_token: token,
            };
            insert_event(&mut *tx, &claimed.id, "state", &state_event(JobState::Running), now)
                .await?;
            tx.commit().await?;
            Ok(Some(claimed))
        }

        pub async fn heartbeat(
            &self,
            id: &str,
            token: &str,
            lease_ms: i64,
        ) -> Result<Option<bool>, DbError> {
            let now = now_ms();
            let row = sqlx::query(
                "UPDATE jobs SET lease_expires_at = $3, updated_at = $4 \
                 WHERE id = $1 AND lease_token = $2 AND state = 'running' RETURNING cancel_requested",
            )
            .bind(id)
            .bind(token)
            .bind(now + lease_ms)
            .bind(now)
            .fetch_optional(&self.pool)
            .await?;
            match row {
                None => Ok(None),
                Some(r) => Ok(Some(r.try_get::<bool, _>("cancel_requested")?)),
            }
        }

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
            let now = now_ms();
            let record = serde_json::to_string(record)?;
            let resume = serde_json::to_string(resume_state)?;
            let mut tx = self.begin_write().await?;
            // The fence: touching the job row proves the lease is still ours and the job is
            // still running; in PostgreSQL it also locks the row until commit.
            let fenced = sqlx::query(
                "UPDATE jobs SET updated_at = $3 WHERE id = $1 AND lease_token = $2 AND state = 'running'",
            )
            .bind(id)
            .bind(token)
            .bind(now)
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if fenced != 1 {
                tx.rollback().await?;
                return Ok(false);
            }
            sqlx::query(
                "INSERT INTO job_iterations (job_id, iteration, record, resume_state, worker_id, \
                 attempt, created_at) VALUES ($1, $2, $3, $4, $5, $6, $7)",
            )
            .bind(id)
            .bind(iteration)
            .bind(&record)
            .bind(&resume)
            .bind(worker_id)
            .bind(attempt)
            .bind(now)
            .execute(&mut *tx)
            .await?;
            // Only the last iteration's resume state is ever read: the earlier ones (an
            // optimization's carries its warm trim, tens of kB) are cleared as the next arrives.
            sqlx::query(
                "UPDATE job_iterations SET resume_state = 'null' \
                 WHERE job_id = $1 AND iteration < $2 AND resume_state <> 'null'",
            )
            .bind(id)
            .bind(iteration)
            .execute(&mut *tx)
            .await?;
            let data = format!("{{\"iteration\":{iteration},\"record\":{record}}}");
            insert_event(&mut *tx, id, "iteration", &data, now).await?;
            tx.commit().await?;
            Ok(true)
        }

        pub async fn set_progress(
            &self,
            id: &str,
            token: &str,
            fraction: f64,
            message: &str,
        ) -> Result<bool, DbError> {
            let n = sqlx::query(
                "UPDATE jobs SET progress = $3, progress_message = $4, updated_at = $5 \
                 WHERE id = $1 AND lease_token = $2 AND state = 'running'",
            )
            .bind(id)
            .bind(token)
            .bind(fraction)
            .bind(message)
            .bind(now_ms())
            .execute(&self.pool)
            .await?
            .rows_affected();
            Ok(n == 1)
        }

        pub async fn finish(
            &self,
            id: &str,
            token: &str,
            state: JobState,
            result: Option<&Value>,
            error: Option<&Value>,
        ) -> Result<bool, DbError> {
            let now = now_ms();
            let result = result.map(serde_json::to_string).transpose()?;
            let error = error.map(serde_json::to_string).transpose()?;
            let progress_done = state == JobState::Succeeded;
            let mut tx = self.begin_write().await?;
            let n = sqlx::query(
                "UPDATE jobs SET state = $3, result = $4, error = $5, finished_at = $6, \
                 updated_at = $6, lease_token = NULL, lease_expires_at = NULL, \
                 progress = CASE WHEN $7 THEN 1.0 ELSE progress END \
                 WHERE id = $1 AND lease_token = $2 AND state = 'running'",
            )
            .bind(id)
            .bind(token)
            .bind(state.as_str())
            .bind(&result)
            .bind(&error)
            .bind(now)
            .bind(progress_done)
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if n != 1 {
                tx.rollback().await?;
                return Ok(false);
            }
            insert_event(&mut *tx, id, "state", &state_event(state), now).await?;
            tx.commit().await?;
            Ok(true)
        }

        pub async fn release(
            &self,
            id: &str,
            token: &str,
            refund_attempt: bool,
            error: Option<&Value>,
            backoff_ms: i64,
        ) -> Result<bool, DbError> {
            let now = now_ms();
            let error = error.map(serde_json::to_string).transpose()?;
            let mut tx = self.begin_write().await?;
            let n = sqlx::query(
                "UPDATE jobs SET state = 'retrying', lease_token = NULL, lease_expires_at = NULL, \
                 attempts = attempts - CASE WHEN $3 THEN 1 ELSE 0 END, error = $4, \
                 run_after = $5, updated_at = $6 \
                 WHERE id = $1 AND lease_token = $2 AND state = 'running'",
            )
            .bind(id)
            .bind(token)
            .bind(refund_attempt)
            .bind(&error)
            .bind(now + backoff_ms)
            .bind(now)
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if n != 1 {
                tx.rollback().await?;
                return Ok(false);
            }
            insert_event(&mut *tx, id, "state", &state_event(JobState::Retrying), now).await?;
            tx.commit().await?;
            Ok(true)
        }

        pub async fn sweep_expired(
            &self,
            backoff_ms: i64,
        ) -> Result<Vec<(String, JobState)>, DbError> {
            let now = now_ms();
            let expired = sqlx::query(
                "SELECT id, attempts, max_attempts, cancel_requested FROM jobs \
                 WHERE state = 'running' AND lease_expires_at < $1 ORDER BY id LIMIT 100",
            )
            .bind(now)
            .fetch_all(&self.pool)
            .await?;
            let mut out = Vec::new();
            for r in expired {
                let id: String = r.try_get("id")?;
                let attempts: i64 = r.try_get("attempts")?;
                let max_attempts: i64 = r.try_get("max_attempts")?;
                let cancel: bool = r.try_get("cancel_requested")?;
                let (state, error) = if cancel {
                    (JobState::Cancelled, None)
                } else if attempts >= max_attempts {
                    let e = serde_json::json!({
                        "code": "lease-expired",
                        "message": format!("the worker's lease expired on attempt {attempts} of {max_attempts}; no attempts left"),
                        "details": {"attempts": attempts},
                    });
                    (JobState::Failed, Some(e.to_string()))
                } else {
                    let e = serde_json::json!({
                        "code": "lease-expired",
                        "message": format!("the worker's lease expired on attempt {attempts} of {max_attempts}; retrying"),
                        "details": {"attempts": attempts},
                    });
                    (JobState::Retrying, Some(e.to_string()))
                };
                let finished = if state.is_terminal() { Some(now) } else { None };
                let mut tx = self.begin_write().await?;
                // Re-check the expiry inside the write: a heartbeat may have landed since.
                let n = sqlx::query(
                    "UPDATE jobs SET state = $2, error = $3, lease_token = NULL, \
                     lease_expires_at = NULL, run_after = $4, finished_at = $5, updated_at = $6 \
                     WHERE id = $1 AND state = 'running' AND lease_expires_at < $6",
                )
                .bind(&id)
                .bind(state.as_str())
                .bind(&error)
                .bind(now + backoff_ms)
                .bind(finished)
                .bind(now)
                .execute(&mut *tx)
                .await?
                .rows_affected();
                if n == 1 {
                    insert_event(&mut *tx, &id, "state", &state_event(state), now).await?;
                    tx.commit().await?;
                    out.push((id, state));
                } else {
                    tx.rollback().await?;
                }
            }
            Ok(out)
        }

        pub async fn ensure_tenant(&self, name: &str, secret: &str) -> Result<bool, DbError> {
            let mut tx = self.begin_write().await?;
            let exists: Option<String> = sqlx::query_scalar("SELECT name FROM tenants WHERE name = $1")
                .bind(name)
                .fetch_optional(&mut *tx)
                .await?;
            if exists.is_some() {
                tx.commit().await?;
                return Ok(false);
            }
            sqlx::query("INSERT INTO tenants (name, webhook_secret, created_at) VALUES ($1, $2, $3)")
                .bind(name)
                .bind(secret)
                .bind(now_ms())
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(true)
        }

        pub async fn tenant(&self, name: &str) -> Result<Option<TenantRow>, DbError> {
            let row = sqlx::query(
                "SELECT name, webhook_secret, max_job_cpu_seconds FROM tenants WHERE name = $1",
            )
            .bind(name)
            .fetch_optional(&self.pool)
            .await?;
            row.map(|r| {
                Ok(TenantRow {
                    name: r.try_get("name")?,
                    webhook_secret: r.try_get("webhook_secret")?,
                    max_job_cpu_seconds: r.try_get("max_job_cpu_seconds")?,
                })
            })
            .transpose()
        }

        pub async fn set_tenant_budget(&self, name: &str, seconds: Option<f64>) -> Result<bool, DbError> {
            let n = sqlx::query("UPDATE tenants SET max_job_cpu_seconds = $2 WHERE name = $1")
                .bind(name)
                .bind(seconds)
                .execute(&self.pool)
                .await?
                .rows_affected();
            Ok(n == 1)
        }

        pub async fn insert_key(&self, key: &KeyRow) -> Result<(), DbError> {
            sqlx::query(
                "INSERT INTO api_keys (id, tenant, role, salt, hash, created_at) \
                 VALUES ($1, $2, $3, $4, $5, $6)",
            )
            .bind(&key.id)
            .bind(&key.tenant)
            .bind(&key.role)
            .bind(&key.salt)
            .bind(&key.hash)
            .bind(key.created_at)
            .execute(&self.pool)
            .await?;
            Ok(())
        }

        pub async fn find_key(&self, id: &str) -> Result<Option<KeyRow>, DbError> {
            let row = sqlx::query(concat!("SELECT ", key_columns!(), " FROM api_keys WHERE id = $1"))
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
            row.map(|r| key_from_row(&r)).transpose()
        }

        pub async fn list_keys(&self) -> Result<Vec<KeyRow>, DbError> {
            let rows = sqlx::query(concat!("SELECT ", key_columns!(), " FROM api_keys ORDER BY created_at, id"))
                .fetch_all(&self.pool)
                .await?;
            rows.iter().map(key_from_row).collect()
        }

        pub async fn revoke_key(&self, id: &str) -> Result<bool, DbError> {
            let n = sqlx::query(
                "UPDATE api_keys SET revoked_at = $2 WHERE id = $1 AND revoked_at IS NULL",
            )
            .bind(id)
            .bind(now_ms())
            .execute(&self.pool)
            .await?
            .rows_affected();
            Ok(n == 1)
        }

        pub async fn touch_key(&self, id: &str) -> Result<(), DbError> {
            let now = now_ms();
            // At most one write a minute per key.
            sqlx::query(
                "UPDATE api_keys SET last_used_at = $2 WHERE id = $1 \
                 AND (last_used_at IS NULL OR last_used_at < $3)",
            )
            .bind(id)
            .bind(now)
            .bind(now - 60_000)
            .execute(&self.pool)
            .await?;
            Ok(())
        }

        pub async fn active_keys(&self) -> Result<i64, DbError> {
            Ok(sqlx::query_scalar("SELECT COUNT(*) FROM api_keys WHERE revoked_at IS NULL")
                .fetch_one(&self.pool)
                .await?)
        }

        pub async fn record_audit(
            &self,
            job_id: &str,
            tenant: Option<&str>,
            key_id: Option<&str>,
            action: &str,
        ) -> Result<(), DbError> {
            insert_audit(&self.pool, job_id, tenant, key_id, action, now_ms()).await
        }

        pub async fn audit(&self, job_id: &str) -> Result<Vec<AuditRow>, DbError> {
            let rows = sqlx::query(
                "SELECT tenant, key_id, action, at FROM job_audit WHERE job_id = $1 ORDER BY seq",
            )
            .bind(job_id)
            .fetch_all(&self.pool)
            .await?;
            rows.iter()
                .map(|r| {
                    Ok(AuditRow {
                        tenant: r.try_get("tenant")?,
                        key_id: r.try_get("key_id")?,
                        action: r.try_get("action")?,
                        at: r.try_get("at")?,
                    })
                })
                .collect()
        }

        pub async fn delete_job(&self, id: &str) -> Result<DeleteOutcome, DbError> {
            let mut tx = self.begin_write().await?;
            let state: Option<String> = sqlx::query_scalar("SELECT state FROM jobs WHERE id = $1")
                .bind(id)
                .fetch_optional(&mut *tx)
                .await?;
            let Some(state) = state.and_then(|s| JobState::parse(&s)) else {
                tx.rollback().await?;
                return Ok(DeleteOutcome::NotFound);
            };
            if !state.is_terminal() {
                tx.rollback().await?;
                return Ok(DeleteOutcome::NotTerminal(state));
            }
            for table in ["job_iterations", "job_events", "webhook_deliveries"] {
                sqlx::query(sqlx::AssertSqlSafe(format!("DELETE FROM {table} WHERE job_id = $1")))
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
            }
            sqlx::query("DELETE FROM jobs WHERE id = $1")
                .bind(id)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(DeleteOutcome::Deleted)
        }

        pub async fn claim_webhook(&self, lease_ms: i64) -> Result<Option<WebhookDue>, DbError> {
            let now = now_ms();
            let mut tx = self.begin_write().await?;
            let row = sqlx::query($webhook_claim)
                .bind(now)
                .bind(now + lease_ms)
                .fetch_optional(&mut *tx)
                .await?;
            tx.commit().await?;
            row.map(|r| {
                Ok(WebhookDue {
                    job_id: r.try_get("id")?,
                    url: r.try_get::<Option<String>, _>("notify_url")?.unwrap_or_default(),
                    tenant: r.try_get("tenant")?,
                    attempt: r.try_get("webhook_attempts")?,
                })
            })
            .transpose()
        }

        #[allow(clippy::too_many_arguments)]
        pub async fn record_delivery(
            &self,
            job_id: &str,
            attempt: i64,
            url: &str,
            status_code: Option<i64>,
            error: Option<&str>,
            outcome: WebhookOutcome,
        ) -> Result<(), DbError> {
            let now = now_ms();
            let mut tx = self.begin_write().await?;
            sqlx::query(
                "INSERT INTO webhook_deliveries (job_id, attempt, url, status_code, error, at) \
                 VALUES ($1, $2, $3, $4, $5, $6)",
            )
            .bind(job_id)
            .bind(attempt)
            .bind(url)
            .bind(status_code)
            .bind(error)
            .bind(now)
            .execute(&mut *tx)
            .await?;
            let (state, next_at): (&str, Option<i64>) = match outcome {
                WebhookOutcome::Delivered => ("delivered", None),
                WebhookOutcome::GaveUp => ("failed", None),
                WebhookOutcome::RetryAfterMs(ms) => ("pending", Some(now + ms)),
            };
            sqlx::query("UPDATE jobs SET webhook_state = $2, webhook_next_at = $3 WHERE id = $1")
                .bind(job_id)
                .bind(state)
                .bind(next_at)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(())
        }

        pub async fn deliveries(&self, job_id: &str) -> Result<Vec<DeliveryRow>, DbError> {
            let rows = sqlx::query(
                "SELECT attempt, url, status_code, error, at FROM webhook_deliveries \
                 WHERE job_id = $1 ORDER BY seq",
            )
            .bind(job_id)
            .fetch_all(&self.pool)
            .await?;
            rows.iter()
                .map(|r| {
                    Ok(DeliveryRow {
                        attempt: r.try_get("attempt")?,
                        url: r.try_get("url")?,
                        status_code: r.try_get("status_code")?,
                        error: r.try_get("error")?,
                        at: r.try_get("at")?,
                    })
                })
                .collect()
        }

        pub async fn count_by_state(&self) -> Result<Vec<(JobState, i64)>, DbError> {
            let rows = sqlx::query("SELECT state, COUNT(*) AS n FROM jobs GROUP BY state")
                .fetch_all(&self.pool)
                .await?;
            let mut out = Vec::new();
            for r in rows {
                let s: String = r.try_get("state")?;
                if let Some(st) = JobState::parse(&s) {
                    out.push((st, r.try_get::<i64, _>("n")?));
                }
            }
            Ok(out)
        }
    };
}

/// The column list every job query selects, in the order [`job_from_row`] reads by name.
macro_rules! job_columns {
    () => {
        "id, kind, state, spec, idempotency_key, progress, progress_message, result, error, \
         attempts, max_attempts, cancel_requested, worker_id, created_at, started_at, \
         finished_at, updated_at, tenant, key_id, notify_url, webhook_state"
    };
}

/// [`job_columns!`] without the documents: `spec` reads as JSON `null` and `result` as absent.
macro_rules! job_summary_columns {
    () => {
        "id, kind, state, CAST('null' AS TEXT) AS spec, idempotency_key, progress, \
         progress_message, CAST(NULL AS TEXT) AS result, error, attempts, max_attempts, \
         cancel_requested, worker_id, created_at, started_at, finished_at, updated_at, tenant, \
         key_id, notify_url, webhook_state"
    };
}

/// The column list of `key_from_row`.
macro_rules! key_columns {
    () => {
        "id, tenant, role, salt, hash, created_at, last_used_at, revoked_at"
    };
}

/// Generates `job_from_row`, `insert_event` and `is_unique_violation` for one back end.
macro_rules! row_helpers {
    ($db:ty, $row:ty) => {
        fn job_from_row(r: &$row) -> Result<JobRow, DbError> {
            let state: String = r.try_get("state")?;
            let json = |col: &str| -> Result<Option<Value>, DbError> {
                let s: Option<String> = r.try_get(col)?;
                Ok(s.map(|s| serde_json::from_str(&s)).transpose()?)
            };
            Ok(JobRow {
                id: r.try_get("id")?,
                kind: r.try_get("kind")?,
                state: JobState::parse(&state).ok_or_else(|| {
                    DbError::Sqlx(sqlx::Error::Decode(format!("bad state {state}").into()))
                })?,
                spec: serde_json::from_str(&r.try_get::<String, _>("spec")?)?,
                idempotency_key: r.try_get("idempotency_key")?,
                progress: r.try_get("progress")?,
                progress_message: r.try_get("progress_message")?,
                result: json("result")?,
                error: json("error")?,
                attempts: r.try_get("attempts")?,
                max_attempts: r.try_get("max_attempts")?,
                cancel_requested: r.try_get("cancel_requested")?,
                worker_id: r.try_get("worker_id")?,
                created_at: r.try_get("created_at")?,
                started_at: r.try_get("started_at")?,
                finished_at: r.try_get("finished_at")?,
                updated_at: r.try_get("updated_at")?,
                tenant: r.try_get("tenant")?,
                key_id: r.try_get("key_id")?,
                notify_url: r.try_get("notify_url")?,
                webhook_state: r.try_get("webhook_state")?,
            })
        }

        fn key_from_row(r: &$row) -> Result<KeyRow, DbError> {
            Ok(KeyRow {
                id: r.try_get("id")?,
                tenant: r.try_get("tenant")?,
                role: r.try_get("role")?,
                salt: r.try_get("salt")?,
                hash: r.try_get("hash")?,
                created_at: r.try_get("created_at")?,
                last_used_at: r.try_get("last_used_at")?,
                revoked_at: r.try_get("revoked_at")?,
            })
        }

        async fn insert_audit<'c, E>(
            ex: E,
            job_id: &str,
            tenant: Option<&str>,
            key_id: Option<&str>,
            action: &str,
            now: i64,
        ) -> Result<(), DbError>
        where
            E: sqlx::Executor<'c, Database = $db>,
        {
            sqlx::query(
                "INSERT INTO job_audit (job_id, tenant, key_id, action, at) VALUES ($1, $2, $3, $4, $5)",
            )
            .bind(job_id)
            .bind(tenant)
            .bind(key_id)
            .bind(action)
            .bind(now)
            .execute(ex)
            .await?;
            Ok(())
        }

        async fn insert_event<'c, E>(
            ex: E,
            job_id: &str,
            event: &str,
            data: &str,
            now: i64,
        ) -> Result<(), DbError>
        where
            E: sqlx::Executor<'c, Database = $db>,
        {
            sqlx::query(
                "INSERT INTO job_events (job_id, event, data, created_at) VALUES ($1, $2, $3, $4)",
            )
            .bind(job_id)
            .bind(event)
            .bind(data)
            .bind(now)
            .execute(ex)
            .await?;
            Ok(())
        }

        fn is_unique_violation(e: &sqlx::Error) -> bool {
            matches!(e, sqlx::Error::Database(d) if d.is_unique_violation())
        }
    };
}

pub(crate) use job_columns;
pub(crate) use job_summary_columns;
pub(crate) use key_columns;
pub(crate) use row_helpers;
pub(crate) use store_methods;

/// The embedded migrations of one backend, in order (`0001_init.sql`, `0002_tenants.sql`, …),
/// applied by `migrate`.
pub(crate) fn migrator(steps: &[(&'static str, &'static str)]) -> sqlx::migrate::Migrator {
    use sqlx::migrate::{Migration, MigrationType, Migrator};
    use sqlx::SqlSafeStr;
    Migrator::with_migrations(
        steps
            .iter()
            .enumerate()
            .map(|(i, (name, sql))| {
                Migration::new(
                    i as i64 + 1,
                    (*name).into(),
                    MigrationType::Simple,
                    sql.into_sql_str(),
                    false,
                )
            })
            .collect(),
    )
}
