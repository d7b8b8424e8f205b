//! Workers: claim a job, run it on the blocking pool, store what it produces, finish it.
//!
//! Per running job there are two activities:
//! - the compute thread (`spawn_blocking`) runs [`JobRunner::run`] with a [`DbObserver`] whose
//!   every write (iteration + resume state, progress) is fenced by the lease token, and whose
//!   `is_cancelled` reads an `AtomicBool`;
//! - the heartbeat task (on the async runtime, so a long iteration cannot starve it) renews the
//!   lease every `heartbeat` and, every `cancel_poll` in between, reads the job's
//!   `cancel_requested` into that flag; if the lease is gone it raises the lost flag. The
//!   pipeline reads the flags inside its long computations ([`crate::cancel`]), so a cancel
//!   lands within about a second, and at once when this process answered the cancel request
//!   ([`RunningJobs`]).
//!
//! A panic inside the job is caught (`catch_unwind`) and fails the job with code `worker-panic`;
//! the worker goes on with the next job.

use super::{error_json, JobRunner, RunningJobs};
use crate::job::{JobError, JobObserver, ObserverError, ResumeFrom};
use crate::service::db::{Claimed, JobState, Store};
use serde_json::Value;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::runtime::Handle;
use tokio::sync::{watch, Notify};
use tracing::Instrument;

/// What a worker needs; shared by every worker of a process.
#[derive(Clone)]
pub struct WorkerContext {
    pub store: Store,
    pub runner: Arc<dyn JobRunner>,
    pub lease: Duration,
    pub heartbeat: Duration,
    pub poll_interval: Duration,
    pub retry_backoff: Duration,
    pub iteration_delay: Duration,
    /// Wakes idle workers when this process queues a job.
    pub wake: Arc<Notify>,
    /// Identifies this process in leases and stored iterations.
    pub process_id: String,
    /// How often a running job's cancel flag is read between heartbeats.
    pub cancel_poll: Duration,
    /// The running jobs' cancel flags, for cancels answered by this process.
    pub running: RunningJobs,
    /// Running jobs per tenant at most (0 = no limit).
    pub max_running_per_tenant: i64,
    /// Wall time one attempt may run before the job fails with code `timeout`.
    pub job_timeout: Option<Duration>,
}

/// One worker's loop: claim, run, repeat, until `stop` turns true.
pub async fn run(ctx: WorkerContext, index: usize, mut stop: watch::Receiver<bool>) {
    let worker_id = format!("{}/{index}", ctx.process_id);
    loop {
        if *stop.borrow() {
            break;
        }
        match ctx
            .store
            .claim(
                &worker_id,
                ctx.lease.as_millis() as i64,
                ctx.max_running_per_tenant,
            )
            .await
        {
            Ok(Some(job)) => {
                let span = tracing::info_span!("job", id = %job.id, kind = %job.kind, attempt = job.attempt);
                run_claimed(&ctx, &worker_id, job, stop.clone())
                    .instrument(span)
                    .await;
                continue;
            }
            Ok(None) => {}
            Err(e) => tracing::error!(error = %e, worker = %worker_id, "claim failed"),
        }
        tokio::select! {
            _ = ctx.wake.notified() => {}
            _ = tokio::time::sleep(ctx.poll_interval) => {}
            r = stop.changed() => if r.is_err() { break },
        }
    }
}

/// Run one claimed job to its end (or to the loss of its lease).
async fn run_claimed(
    ctx: &WorkerContext,
    worker_id: &str,
    job: Claimed,
    mut stop: watch::Receiver<bool>,
) {
    tracing::info!("started");
    metrics::counter!("rotoropt_jobs_started_total").increment(1);
    let cancel = Arc::new(AtomicBool::new(false));
    let lost = Arc::new(AtomicBool::new(false));
    let shutting_down = Arc::new(AtomicBool::new(false));
    let timed_out = Arc::new(AtomicBool::new(false));
    let token = job.lease_token.clone();
    // The wall-time limit stops the job like a cancel; it then fails with code `timeout`.
    let timer = ctx.job_timeout.map(|limit| {
        let (flag, cancel) = (timed_out.clone(), cancel.clone());
        tokio::spawn(async move {
            tokio::time::sleep(limit).await;
            flag.store(true, Ordering::SeqCst);
            cancel.store(true, Ordering::SeqCst);
        })
    });
    let _registered = ctx.running.register(&job.id, cancel.clone());

    // Heartbeat: renews the lease, reads the cancel flag, notices shutdown.
    let hb = {
        let (store, id, token) = (ctx.store.clone(), job.id.clone(), token.clone());
        let (cancel, lost, shutting_down) = (cancel.clone(), lost.clone(), shutting_down.clone());
        let (every, lease) = (ctx.heartbeat, ctx.lease.as_millis() as i64);
        let poll_every = ctx.cancel_poll;
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(every);
            tick.tick().await;
            let mut poll = tokio::time::interval(poll_every);
            poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            poll.tick().await;
            let mut watching = true;
            loop {
                tokio::select! {
                    _ = tick.tick() => {}
                    _ = poll.tick() => {
                        // A read only; the lease is renewed by the heartbeat above.
                        match store.cancel_requested(&id, &token).await {
                            Ok(Some(true)) => cancel.store(true, Ordering::SeqCst),
                            Ok(_) => {}
                            Err(e) => tracing::debug!(error = %e, "cancel poll failed"),
                        }
                        continue;
                    }
                    r = stop.changed(), if watching => {
                        if r.is_err() || *stop.borrow() {
                            shutting_down.store(true, Ordering::SeqCst);
                            watching = false;
                        }
                        continue;
                    }
                }
                match store.heartbeat(&id, &token, lease).await {
                    Ok(Some(c)) => {
                        if c {
                            cancel.store(true, Ordering::SeqCst);
                        }
                    }
                    Ok(None) => {
                        lost.store(true, Ordering::SeqCst);
                        break;
                    }
                    // A transient database error: keep trying until the lease runs out.
                    Err(e) => tracing::warn!(error = %e, "heartbeat failed"),
                }
            }
        })
    };

    let resume = match load_resume(&ctx.store, &job.id).await {
        Ok(r) => r,
        Err(e) => {
            tracing::error!(error = %e, "could not read resume state; releasing the job");
            hb.abort();
            let _ = ctx
                .store
                .release(
                    &job.id,
                    &token,
                    false,
                    None,
                    ctx.retry_backoff.as_millis() as i64,
                )
                .await;
            return;
        }
    };
    if let Some(r) = &resume {
        tracing::info!(from = r.iteration, "resuming");
    }

    let observer = DbObserver {
        handle: Handle::current(),
        store: ctx.store.clone(),
        id: job.id.clone(),
        token: token.clone(),
        worker_id: worker_id.to_string(),
        attempt: job.attempt,
        cancel: cancel.clone(),
        lost: lost.clone(),
        shutting_down: shutting_down.clone(),
        delay: ctx.iteration_delay,
        last_progress: None,
        started: Instant::now(),
    };
    let runner = ctx.runner.clone();
    let spec = job.spec.clone();
    let outcome = tokio::task::spawn_blocking(move || {
        let mut observer = observer;
        std::panic::catch_unwind(AssertUnwindSafe(|| {
            runner.run(&spec, resume, &mut observer)
        }))
    })
    .await;
    hb.abort();
    if let Some(t) = timer {
        t.abort();
    }

    let store = &ctx.store;
    let backoff = ctx.retry_backoff.as_millis() as i64;
    let wrote = match outcome {
        _ if lost.load(Ordering::SeqCst) => {
            tracing::warn!("lease lost; leaving the job to the sweeper");
            Ok(false)
        }
        Ok(Ok(Ok(result))) => {
            store
                .finish(&job.id, &token, JobState::Succeeded, Some(&result), None)
                .await
        }
        Ok(Ok(Err(JobError::Cancelled))) if timed_out.load(Ordering::SeqCst) => {
            let limit = ctx.job_timeout.map_or(0.0, |d| d.as_secs_f64());
            let err = serde_json::json!({
                "code": "timeout",
                "message": format!("the job ran longer than its wall-time limit of {limit} s (--job-timeout-s); its iterations are kept"),
                "details": {"limit_s": limit},
            });
            store
                .finish(&job.id, &token, JobState::Failed, None, Some(&err))
                .await
        }
        Ok(Ok(Err(JobError::Cancelled))) if shutting_down.load(Ordering::SeqCst) => {
            // Stopped by our own shutdown, not by a user: hand the job back, attempt refunded.
            store.release(&job.id, &token, true, None, 0).await
        }
        Ok(Ok(Err(JobError::Cancelled))) => {
            store
                .finish(&job.id, &token, JobState::Cancelled, None, None)
                .await
        }
        Ok(Ok(Err(e))) if e.is_retryable() => {
            store
                .release(&job.id, &token, false, Some(&error_json(&e)), backoff)
                .await
        }
        Ok(Ok(Err(e))) => {
            store
                .finish(
                    &job.id,
                    &token,
                    JobState::Failed,
                    None,
                    Some(&error_json(&e)),
                )
                .await
        }
        Ok(Err(panic)) => {
            let msg = panic_message(&panic);
            tracing::error!(panic = %msg, "job panicked");
            let err = serde_json::json!({
                "code": "worker-panic",
                "message": format!("the computation panicked: {msg}"),
                "details": null,
            });
            store
                .finish(&job.id, &token, JobState::Failed, None, Some(&err))
                .await
        }
        Err(join) => {
            let err = serde_json::json!({
                "code": "worker-panic",
                "message": format!("the compute task failed: {join}"),
                "details": null,
            });
            store
                .finish(&job.id, &token, JobState::Failed, None, Some(&err))
                .await
        }
    };
    match wrote {
        Ok(true) => {
            metrics::counter!("rotoropt_jobs_finished_total").increment(1);
            tracing::info!("finished");
        }
        Ok(false) => tracing::warn!("outcome not stored: the lease was no longer ours"),
        Err(e) => tracing::error!(error = %e, "storing the outcome failed"),
    }
}

/// The last stored iteration's resume state with every record stored before it.
async fn load_resume(
    store: &Store,
    id: &str,
) -> Result<Option<ResumeFrom>, crate::service::db::DbError> {
    let Some((iteration, state)) = store.last_iteration(id).await? else {
        return Ok(None);
    };
    let history = store
        .list_iterations(id, None, iteration + 1)
        .await?
        .into_iter()
        .map(|r| r.record)
        .collect();
    Ok(Some(ResumeFrom {
        iteration: iteration as u64,
        state,
        history,
    }))
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

/// The observer a worker hands to the job: database writes fenced by the lease. It runs on the
/// blocking thread and drives the async store with `Handle::block_on`.
struct DbObserver {
    handle: Handle,
    store: Store,
    id: String,
    token: String,
    worker_id: String,
    attempt: i64,
    cancel: Arc<AtomicBool>,
    lost: Arc<AtomicBool>,
    shutting_down: Arc<AtomicBool>,
    delay: Duration,
    last_progress: Option<Instant>,
    started: Instant,
}

impl JobObserver for DbObserver {
    fn on_iteration(
        &mut self,
        iteration: u64,
        record: &Value,
        resume_state: &Value,
    ) -> Result<(), ObserverError> {
        if self.lost.load(Ordering::SeqCst) {
            return Err(ObserverError("the lease was lost".into()));
        }
        let written = self.handle.block_on(self.store.append_iteration(
            &self.id,
            &self.token,
            iteration as i64,
            record,
            resume_state,
            &self.worker_id,
            self.attempt,
        ));
        match written {
            Ok(true) => {
                metrics::counter!("rotoropt_iterations_total").increment(1);
                if !self.delay.is_zero() {
                    std::thread::sleep(self.delay);
                }
                Ok(())
            }
            Ok(false) => {
                self.lost.store(true, Ordering::SeqCst);
                Err(ObserverError("the lease was lost".into()))
            }
            Err(e) => Err(ObserverError(format!("storing iteration {iteration}: {e}"))),
        }
    }

    fn on_progress(&mut self, fraction: f64, message: &str) {
        // Progress is advisory: write at most every 100 ms, and never fail the job over it.
        let now = Instant::now();
        if self
            .last_progress
            .is_some_and(|t| now.duration_since(t) < Duration::from_millis(100))
            && fraction < 1.0
        {
            return;
        }
        self.last_progress = Some(now);
        let fraction = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
        if let Ok(false) =
            self.handle.block_on(
                self.store
                    .set_progress(&self.id, &self.token, fraction, message),
            )
        {
            self.lost.store(true, Ordering::SeqCst);
        }
    }

    fn elapsed_s(&self) -> Option<f64> {
        Some(self.started.elapsed().as_secs_f64())
    }
    fn cancel_flag(&self) -> crate::cancel::CancelFlag {
        crate::cancel::CancelFlag::any_of([
            self.cancel.clone(),
            self.lost.clone(),
            self.shutting_down.clone(),
        ])
    }
    fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::SeqCst)
            || self.lost.load(Ordering::SeqCst)
            || self.shutting_down.load(Ordering::SeqCst)
    }
}
